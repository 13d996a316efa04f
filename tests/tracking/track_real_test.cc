// The tracker on a real recording (shared data, skipped when absent): --init auto, then every frame
// compared with dlib's per-frame fit (DlibTrackVideo), the only reference these clips have.
// Threshold: dlib itself is ~1.6 % IOD from hand annotations on talking faces, so two good
// trackers can disagree by about twice that; we measured 2.0 % mean, 3.1 % p95 over the whole of
// cap13_edit2 (bench/README.md) and require mean < 3 % and under 2 % of frames beyond 10 %.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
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
      [&](const cv::Mat& bgr) -> std::optional<landmarks::Shape> {
        const auto d = detector.DetectLargest(bgr);
        if (!d) return std::nullopt;
        return d->shape_in_image;
      },
      options, {}, {}, &stats,
      [&](const cv::Mat& bgr, const landmarks::Shape& current) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, DlibBoxFromShape(current)).shape_in_image;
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
// annotation of 12 points on every frame), tracked as `expcap track --init auto` does (luma
// frames, dlib's predictor as the fit): the README's rule (each point's median offset to the
// annotation removed, over the frame's true outer-eye-corner distance) and the frame-to-frame
// jumps. Measured (session 7): mean 1.159 %, max 2.58 %; no point's motion from one frame to the
// next differs from the annotation's by more than 0.054 IOD (dlib per frame: 0.052). Before the
// stabilising scale was bounded frame to frame (BlockTrackerOptions::max_frame_stab_scale_step)
// frame 756, a blink, put the chin 0.142 IOD off the annotation's motion (that frame 4.03 %).
TEST(TrackReal, AnnotatedSliceIsAccurateAndDoesNotJump) {
  EXPCAP_REQUIRE_SHARED_DATA("annotated/talking_dev.truth.csv");
  const auto dir = expcap::testing::SharedDataDir() / "annotated";
  // Truth: frame,x_I,y_I,... by expcap index.
  std::vector<int> idx;
  std::map<int, std::vector<Eigen::Vector2d>> truth;
  {
    std::ifstream in(dir / "talking_dev.truth.csv");
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    std::stringstream header(line);
    std::string cell;
    std::getline(header, cell, ',');
    while (std::getline(header, cell, ',')) {
      if (cell.rfind("x_", 0) == 0) idx.push_back(std::stoi(cell.substr(2)));
    }
    while (std::getline(in, line)) {
      std::stringstream row(line);
      std::getline(row, cell, ',');
      const int f = std::stoi(cell);
      std::vector<Eigen::Vector2d> pts;
      for (size_t k = 0; k < idx.size(); ++k) {
        Eigen::Vector2d p;
        std::getline(row, cell, ',');
        p.x() = std::stod(cell);
        std::getline(row, cell, ',');
        p.y() = std::stod(cell);
        pts.push_back(p);
      }
      truth[f] = pts;
    }
  }
  ASSERT_EQ(idx.size(), 12u);
  ASSERT_EQ(truth.size(), 1000u);
  const auto at = [&](int i) { return static_cast<size_t>(std::find(idx.begin(), idx.end(), i) - idx.begin()); };

  FaceLandmarkDetector detector;
  capture::VideoReaderOptions vo;
  vo.gray = true;  // as expcap track reads it
  auto source = capture::VideoReader::Open(dir / "talking_dev.webm", vo);
  const landmarks::ShapeSequence track = TrackVideo(
      *source, std::nullopt,
      [&](const cv::Mat& image) -> std::optional<landmarks::Shape> {
        const auto d = detector.DetectLargest(image);
        if (!d) return std::nullopt;
        return d->shape_in_image;
      },
      TrackVideoOptions{}, {}, {}, nullptr,
      [&](const cv::Mat& image, const landmarks::Shape& current) -> std::optional<landmarks::Shape> {
        return detector.Refit(image, DlibBoxFromShape(current)).shape_in_image;
      });
  ASSERT_EQ(track.frames.size(), 1000u);
  for (const auto& r : track.frames) ASSERT_TRUE(r.success) << "frame " << r.frame_index;

  const auto tracked = [&](int f, size_t k) { return track.frames[static_cast<size_t>(f)].shape[idx[k]]; };
  // Each point's median offset (track - truth), per coordinate.
  std::vector<Eigen::Vector2d> offset(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) {
    std::vector<double> dx, dy;
    for (const auto& [f, pts] : truth) {
      dx.push_back(tracked(f, k).x() - pts[k].x());
      dy.push_back(tracked(f, k).y() - pts[k].y());
    }
    const auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    };
    offset[k] = Eigen::Vector2d(median(dx), median(dy));
  }
  double sum = 0.0, worst = 0.0, worst_jump = 0.0;
  int worst_frame = -1, jump_frame = -1, jump_point = -1;
  for (const auto& [f, pts] : truth) {
    const double iod = (pts[at(35)] - pts[at(44)]).norm();
    double e = 0.0;
    for (size_t k = 0; k < idx.size(); ++k) e += (tracked(f, k) - offset[k] - pts[k]).norm();
    e /= static_cast<double>(idx.size()) * iod;
    sum += e;
    if (e > worst) worst = e, worst_frame = f;
    if (f == 0 || !truth.count(f - 1)) continue;
    for (size_t k = 0; k < idx.size(); ++k) {
      const double jump = ((tracked(f, k) - tracked(f - 1, k)) - (pts[k] - truth[f - 1][k])).norm() / iod;
      if (jump > worst_jump) worst_jump = jump, jump_frame = f, jump_point = idx[k];
    }
  }
  const double mean = sum / static_cast<double>(truth.size());
  std::printf("annotated slice: mean %.3f %%, max %.2f %% (frame %d); largest jump against the "
              "annotation's motion %.3f IOD (frame %d, point %d)\n",
              100 * mean, 100 * worst, worst_frame, worst_jump, jump_frame, jump_point);
  EXPECT_LT(mean, 0.0120);        // dlib per frame: 1.32 %
  EXPECT_LT(worst, 0.035);        // no frame near the 10 %
  EXPECT_LT(worst_jump, 0.08);    // dlib per frame: 0.052
}

}  // namespace
}  // namespace expcap::tracking
