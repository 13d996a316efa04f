// The tracker on a real recording (shared data, skipped when absent): --init auto, then every frame
// compared with dlib's per-frame fit (DlibTrackVideo), the only reference these clips have.
// Threshold: dlib itself is ~1.6 % IOD from hand annotations on talking faces, so two good
// trackers can disagree by about twice that; we measured 2.0 % mean, 3.1 % p95 over the whole of
// cap13_edit2 (bench/README.md) and require mean < 3 % and under 2 % of frames beyond 10 %.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/compare.h"
#include "expcap/tracking/dlib_tracker.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "test_support.h"

namespace expcap::tracking {
namespace {

TEST(TrackReal, Cap13AgreesWithDlibPerFrame) {
  EXPCAP_REQUIRE_SHARED_DATA("videos/cap13_edit2.mp4");
  const auto video = expcap::testing::SharedDataDir() / "videos/cap13_edit2.mp4";
  constexpr int64_t kFrames = 300;
  FaceLandmarkDetector detector;
  TrackVideoOptions options;
  options.max_frames = kFrames;
  auto source = capture::VideoReader::Open(video);
  TrackVideoStats stats;
  const landmarks::ShapeSequence track = TrackVideo(
      *source, std::nullopt,
      [&](const cv::Mat& bgr, const std::optional<landmarks::Shape>& last) {
        return Redetect(detector, bgr, last);
      },
      options, {}, {}, &stats,
      [&](const cv::Mat& bgr, const cv::Rect& box) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, box).shape_in_image;
      });
  ASSERT_EQ(static_cast<int64_t>(track.frames.size()), kFrames);
  auto again = capture::VideoReader::Open(video);
  DlibTrackOptions dlib_options;
  dlib_options.max_frames = kFrames;
  const landmarks::ShapeSequence reference = DlibTrackVideo(*again, detector, dlib_options);
  const landmarks::CompareResult cmp = landmarks::CompareSequences(track, reference);
  std::printf("cap13 first %lld frames vs dlib: mean %.2f %%, median %.2f %%, p95 %.2f %%, "
              "max %.2f %%, over 10 %%: %.2f %%, lost %lld\n",
              static_cast<long long>(kFrames), 100 * cmp.mean_nme, 100 * cmp.median_nme,
              100 * cmp.p95_nme, 100 * cmp.worst_nme, 100 * cmp.fraction_over_threshold,
              static_cast<long long>(stats.lost));
  EXPECT_LT(cmp.mean_nme, 0.03);
  EXPECT_LT(cmp.fraction_over_threshold, 0.02);
  EXPECT_EQ(stats.lost, 0);
}


// The annotated dev slice (shared data: 1000 frames of a talking face with the recording's own
// annotation of 12 points on every frame): its truth (frame -> points, by expcap index `idx`).
struct SliceTruth {
  std::vector<int> idx;
  std::map<int, std::vector<Eigen::Vector2d>> points;
};

SliceTruth ReadSliceTruth(const std::filesystem::path& csv) {
  SliceTruth t;
  std::ifstream in(csv);
  std::string line;
  if (!std::getline(in, line)) return t;
  std::stringstream header(line);
  std::string cell;
  std::getline(header, cell, ',');
  while (std::getline(header, cell, ',')) {
    if (cell.rfind("x_", 0) == 0) t.idx.push_back(std::stoi(cell.substr(2)));
  }
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::getline(row, cell, ',');
    const int f = std::stoi(cell);
    std::vector<Eigen::Vector2d> pts;
    for (size_t k = 0; k < t.idx.size(); ++k) {
      Eigen::Vector2d p;
      std::getline(row, cell, ',');
      p.x() = std::stod(cell);
      std::getline(row, cell, ',');
      p.y() = std::stod(cell);
      pts.push_back(p);
    }
    t.points[f] = pts;
  }
  return t;
}

// The slice tracked as `expcap track` does (luma frames, dlib's predictor as the fit): --init auto
// (`first` empty) or from given first-frame points.
landmarks::ShapeSequence TrackSlice(const std::filesystem::path& video, FaceLandmarkDetector& detector,
                                    const std::optional<landmarks::Shape>& first,
                                    const TrackVideoOptions& options = {}) {
  capture::VideoReaderOptions vo;
  vo.gray = true;  // as expcap track reads it
  auto source = capture::VideoReader::Open(video, vo);
  return TrackVideo(
      *source, first,
      [&](const cv::Mat& image, const std::optional<landmarks::Shape>& last) {
        return Redetect(detector, image, last);
      },
      options, {}, {}, nullptr,
      [&](const cv::Mat& image, const cv::Rect& box) -> std::optional<landmarks::Shape> {
        return detector.Refit(image, box).shape_in_image;
      });
}

// The README's rule: each point's median offset (track - truth, per coordinate) removed, the
// mean distance over the 12 points / the frame's true outer-eye-corner distance. Returns the mean
// over the frames; `worst` / `worst_frame` the worst frame; `worst_jump` (IOD), `jump_frame`,
// `jump_point` the largest difference between a point's frame-to-frame motion and the truth's.
struct SliceScore {
  double mean = 0.0, worst = 0.0, worst_jump = 0.0;
  int worst_frame = -1, jump_frame = -1, jump_point = -1;
};

SliceScore ScoreSlice(const SliceTruth& truth, const landmarks::ShapeSequence& track) {
  const auto& idx = truth.idx;
  const auto at = [&](int i) { return static_cast<size_t>(std::find(idx.begin(), idx.end(), i) - idx.begin()); };
  const auto tracked = [&](int f, size_t k) { return track.frames[static_cast<size_t>(f)].shape[idx[k]]; };
  std::vector<Eigen::Vector2d> offset(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) {
    std::vector<double> dx, dy;
    for (const auto& [f, pts] : truth.points) {
      dx.push_back(tracked(f, k).x() - pts[k].x());
      dy.push_back(tracked(f, k).y() - pts[k].y());
    }
    const auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    };
    offset[k] = Eigen::Vector2d(median(dx), median(dy));
  }
  SliceScore s;
  double sum = 0.0;
  for (const auto& [f, pts] : truth.points) {
    const double iod = (pts[at(35)] - pts[at(44)]).norm();
    double e = 0.0;
    for (size_t k = 0; k < idx.size(); ++k) e += (tracked(f, k) - offset[k] - pts[k]).norm();
    e /= static_cast<double>(idx.size()) * iod;
    sum += e;
    if (e > s.worst) s.worst = e, s.worst_frame = f;
    if (f == 0 || !truth.points.count(f - 1)) continue;
    const auto& before = truth.points.at(f - 1);
    for (size_t k = 0; k < idx.size(); ++k) {
      const double jump = ((tracked(f, k) - tracked(f - 1, k)) - (pts[k] - before[k])).norm() / iod;
      if (jump > s.worst_jump) s.worst_jump = jump, s.jump_frame = f, s.jump_point = idx[k];
    }
  }
  s.mean = sum / static_cast<double>(truth.points.size());
  return s;
}

// --init auto, scored. Measured (session 7): mean 1.159 %, max 2.58 %; no point's motion from one
// frame to the next differs from the annotation's by more than 0.054 IOD (dlib per frame: 0.052).
// Before the stabilising scale was bounded frame to frame
// (BlockTrackerOptions::max_frame_stab_scale_step) frame 756, a blink, put the chin 0.142 IOD off
// the annotation's motion (that frame 4.03 %).
TEST(TrackReal, AnnotatedSliceIsAccurateAndDoesNotJump) {
  EXPCAP_REQUIRE_SHARED_DATA("annotated/talking_dev.truth.csv");
  const auto dir = expcap::testing::SharedDataDir() / "annotated";
  const SliceTruth truth = ReadSliceTruth(dir / "talking_dev.truth.csv");
  ASSERT_EQ(truth.idx.size(), 12u);
  ASSERT_EQ(truth.points.size(), 1000u);
  FaceLandmarkDetector detector;
  const landmarks::ShapeSequence track = TrackSlice(dir / "talking_dev.webm", detector, std::nullopt);
  ASSERT_EQ(track.frames.size(), 1000u);
  for (const auto& r : track.frames) ASSERT_TRUE(r.success) << "frame " << r.frame_index;
  const SliceScore s = ScoreSlice(truth, track);
  std::printf("annotated slice: mean %.3f %%, max %.2f %% (frame %d); largest jump against the "
              "annotation's motion %.3f IOD (frame %d, point %d)\n",
              100 * s.mean, 100 * s.worst, s.worst_frame, s.worst_jump, s.jump_frame, s.jump_point);
  EXPECT_LT(s.mean, 0.0120);        // dlib per frame: 1.32 %
  EXPECT_LT(s.worst, 0.035);        // no frame near the 10 %
  EXPECT_LT(s.worst_jump, 0.08);    // dlib per frame: 0.052
}

// Given first points on a real face (the path of `expcap track --init FILE`): the slice started
// from the detector's first-frame points, as detected and with every point moved by 1-4 % IOD in
// a fixed random direction (another annotator's convention; the score removes each point's
// median offset, so a convention kept through the clip costs nothing). As features (the default,
// TrackVideoOptions::given_points) the fit's offset is learned from the first fits and the fit
// then corrects the blocks as with --init auto: 1.173 / 1.180 % (--init auto 1.158 %). As skin
// points the blocks are kept where they look as they did (the generated clips' rule): 1.569 /
// 1.283 %, the chin alone 6.4 % (it slides along the jaw's outline, its block along the skin).
TEST(TrackReal, AnnotatedSliceFromGivenFeaturePointsIsAsAccurateAsFromDetectedOnes) {
  EXPCAP_REQUIRE_SHARED_DATA("annotated/talking_dev.truth.csv");
  const auto dir = expcap::testing::SharedDataDir() / "annotated";
  const SliceTruth truth = ReadSliceTruth(dir / "talking_dev.truth.csv");
  ASSERT_EQ(truth.points.size(), 1000u);
  FaceLandmarkDetector detector;
  capture::VideoReaderOptions vo;
  vo.gray = true;
  auto first_frames = capture::VideoReader::Open(dir / "talking_dev.webm", vo);
  capture::Frame frame0;
  ASSERT_TRUE(first_frames->Read(&frame0));
  const auto d = detector.DetectLargest(capture::Pixels(frame0));
  ASSERT_TRUE(d.has_value());
  landmarks::Shape moved = d->shape_in_image;
  cv::RNG rng(7);
  const double iod = moved.InterOcularDistance();
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const double a = rng.uniform(0.0, 2.0 * std::numbers::pi), r = rng.uniform(0.01, 0.04) * iod;
    moved[i] += Eigen::Vector2d(r * std::cos(a), r * std::sin(a));
  }
  TrackVideoOptions skin;
  skin.given_points = GivenPoints::kSkin;
  for (const auto& [first, name] : {std::pair{d->shape_in_image, "detected"}, std::pair{moved, "moved"}}) {
    const landmarks::ShapeSequence features = TrackSlice(dir / "talking_dev.webm", detector, first);
    const landmarks::ShapeSequence as_skin = TrackSlice(dir / "talking_dev.webm", detector, first, skin);
    ASSERT_EQ(features.frames.size(), 1000u);
    ASSERT_EQ(as_skin.frames.size(), 1000u);
    for (const auto& r : features.frames) ASSERT_TRUE(r.success) << name << " frame " << r.frame_index;
    const SliceScore f = ScoreSlice(truth, features), k = ScoreSlice(truth, as_skin);
    std::printf("annotated slice from given points (%s): as features mean %.3f %%, max %.2f %% "
                "(frame %d); as skin points mean %.3f %%\n",
                name, 100 * f.mean, 100 * f.worst, f.worst_frame, 100 * k.mean);
    EXPECT_LT(f.mean, 0.0125) << name;  // --init auto: 1.158 %; dlib per frame 1.32 %
    EXPECT_LT(f.worst, 0.035) << name;
    EXPECT_LT(f.mean, k.mean - 0.0005) << name;
  }
}

}  // namespace
}  // namespace expcap::tracking
