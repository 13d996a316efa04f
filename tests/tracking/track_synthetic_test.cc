// The tracker on generated faces with exact ground truth (samples::ClipGenerator): every
// expression, several people, head motion, sensor noise, lighting drift; started from the true
// first frame, with default options, i.e. with dlib fused on every frame (dlib itself is
// 3-7 % IOD off on these faces; the bias-corrected re-anchoring must keep the given convention),
// except that the first points are said to be skin points (GivenPoints::kSkin): the generator's
// truth is the material under each point. As features (the default for given points) the
// same clips are 1.52 % off (worst frame 6.4 %): dlib's error on these faces is imported.
// Goal (issue): mean NME under 1 % of the IOD, no frame over 5 %. Measured (session 12, with the
// fit's points that look less like their first frame than the blocks' left out,
// TrackVideoOptions::skin_fit_ncc_margin): mean 0.331 %, worst frame 0.96 % (without: 0.478 /
// 4.2 %); asserted with room: 0.5 % and 2 %.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <thread>
#include <vector>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "synthetic_source.h"

namespace expcap::tracking {
namespace {

testing::TruthScore TrackAndScore(const samples::ClipGenerator& gen, const TrackVideoOptions& options,
                    FaceLandmarkDetector& detector) {
  testing::GeneratorSource source(gen);
  TrackVideoStats stats;
  const landmarks::ShapeSequence track = TrackVideo(
      source, gen.TruthInImage(0), {}, options, {}, {}, &stats,
      [&](const cv::Mat& bgr, const cv::Rect& box) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, box).shape_in_image;
      });
  EXPECT_GT(stats.refits, 0);  // the default re-anchoring really ran
  EXPECT_EQ(static_cast<int>(track.frames.size()), gen.num_frames());
  return testing::ScoreAgainstTruth(track, gen);
}

samples::ClipOptions SmallClip(samples::Expression e, uint64_t seed) {
  samples::ClipOptions o;
  o.expression = e;
  o.width = 400;
  o.height = 300;
  o.iod_px = 80;
  o.frames = 60;
  o.head.translation_px = 15;
  o.head.rotation_deg = 6;
  o.head.scale = 0.04;
  o.noise_sigma = 2.0;
  o.lighting_drift = 0.3;
  o.seed = seed;
  return o;
}

TEST(TrackSynthetic, AllExpressionsSeveralPeopleUnderOnePercent) {
  TrackVideoOptions options;  // defaults: a fit fused on every frame
  options.given_points = GivenPoints::kSkin;
  FaceLandmarkDetector detector;
  double sum = 0, worst = 0;
  int clips = 0;
  for (int person_id = 0; person_id < 3; ++person_id) {
    const samples::Person person = samples::MakePerson(person_id, 1000 + person_id, 80.0);
    for (samples::Expression e : samples::kAllExpressions) {
      const samples::ClipGenerator gen(person, SmallClip(e, 7 + person_id));
      const testing::TruthScore s = TrackAndScore(gen, options, detector);
      std::printf("person %d %-9s mean NME %.3f%%  max %.3f%%  lost %lld\n", person_id,
                  std::string(samples::ExpressionName(e)).c_str(), 100 * s.mean, 100 * s.worst,
                  static_cast<long long>(s.failed));
      EXPECT_EQ(s.failed, 0) << "person " << person_id << " " << samples::ExpressionName(e);
      EXPECT_LT(s.worst, 0.02) << "person " << person_id << " " << samples::ExpressionName(e);
      sum += s.mean;
      worst = std::max(worst, s.worst);
      ++clips;
    }
  }
  std::printf("all: mean NME %.3f%%, worst frame %.3f%%\n", 100 * sum / clips, 100 * worst);
  EXPECT_LT(sum / clips, 0.005);
}

// Given skin points (GivenPoints::kSkin): a fit whose point looks less like the point's first
// frame than the blocks' does is left out of the fusion (TrackVideoOptions::skin_fit_ncc_margin).
// Here the fit is the truth with the brows pulled 0.12 IOD down onto the lids from frame 10 on (as
// dlib's fit of a generated surprise does): the skin track keeps the brows on the truth, while the
// same track without the check, and the track of given feature points, take up the fit's error.
// Both lanes give the same track (the check samples the frame on the caller's thread).
TEST(TrackSynthetic, SkinPointsLeaveOutAFitThatLooksLessLikeTheFirstFrame) {
  const samples::ClipGenerator gen(samples::MakePerson(0, 1000, 80.0),
                                   SmallClip(samples::Expression::kHappiness, 7));
  const auto brows = [] {
    std::vector<int> b;
    for (landmarks::Part part : {landmarks::Part::kBrowLeft, landmarks::Part::kBrowRight}) {
      for (int i : landmarks::PartPoints(part)) b.push_back(i);
    }
    return b;
  }();
  int frame = 0;
  const Refitter wrong_brows = [&](const cv::Mat&, const cv::Rect&) -> std::optional<landmarks::Shape> {
    landmarks::Shape s = gen.TruthInImage(++frame);  // fits run on every frame: call k is frame k
    if (frame >= 10) {
      const double iod = s.InterOcularDistance();
      for (int i : brows) s[i].y() += 0.12 * iod;
    }
    return s;
  };
  // Mean brow error over frames 10.. (IOD units).
  const auto brow_error = [&](const TrackVideoOptions& options) {
    frame = 0;
    testing::GeneratorSource source(gen);
    const landmarks::ShapeSequence track =
        TrackVideo(source, gen.TruthInImage(0), {}, options, {}, {}, nullptr, wrong_brows);
    double sum = 0;
    int n = 0;
    for (const auto& r : track.frames) {
      if (r.frame_index < 10 || !r.success) continue;
      const landmarks::Shape truth = gen.TruthInImage(static_cast<int>(r.frame_index));
      for (int i : brows) sum += (r.shape[i] - truth[i]).norm() / truth.InterOcularDistance();
      n += static_cast<int>(brows.size());
    }
    EXPECT_GT(n, 40 * static_cast<int>(brows.size()));
    return n > 0 ? sum / n : 1.0;
  };
  TrackVideoOptions skin;
  skin.given_points = GivenPoints::kSkin;
  TrackVideoOptions skin_one_thread = skin;
  skin_one_thread.threads = 1;
  TrackVideoOptions unchecked = skin;
  unchecked.skin_fit_ncc_margin = -1;
  const double e_skin = brow_error(skin), e_one = brow_error(skin_one_thread);
  const double e_unchecked = brow_error(unchecked), e_features = brow_error(TrackVideoOptions{});
  std::printf("brows 0.12 IOD off in the fit: skin points %.2f %% of the IOD off (one thread "
              "%.2f %%), without the check %.2f %%, as features %.2f %%\n",
              100 * e_skin, 100 * e_one, 100 * e_unchecked, 100 * e_features);
  EXPECT_LT(e_skin, 0.02);
  EXPECT_EQ(e_skin, e_one);
  EXPECT_GT(e_unchecked, 0.05);
  EXPECT_GT(e_features, 0.08);
}

// The fit on the second thread (TrackVideoOptions::threads = 2, the default) gives the very track
// of one thread: the same records, bit for bit, and the same statistics. The observer, which gets
// each record while the next frame is tracked, gets every frame once, in order, on the calling
// thread, with that frame's own pixels.
TEST(TrackSynthetic, TwoThreadsTrackEqualsOneThread) {
  FaceLandmarkDetector detector;
  const samples::ClipGenerator gen(samples::MakePerson(1, 1001, 80.0),
                                   SmallClip(samples::Expression::kSurprise, 8));
  const Refitter refit = [&](const cv::Mat& image, const cv::Rect& box)
      -> std::optional<landmarks::Shape> {
    return detector.Refit(image, box).shape_in_image;
  };
  std::vector<landmarks::ShapeSequence> tracks;
  std::vector<TrackVideoStats> stats(2);
  for (int threads : {1, 2}) {
    TrackVideoOptions options;
    options.threads = threads;
    testing::GeneratorSource source(gen);
    int64_t next = 0;
    const auto caller = std::this_thread::get_id();
    const FrameObserver observe = [&](const capture::Frame& frame,
                                      const landmarks::FrameRecord& record) {
      EXPECT_EQ(record.frame_index, next++);
      EXPECT_EQ(frame.index, record.frame_index);
      EXPECT_EQ(std::this_thread::get_id(), caller);
      EXPECT_EQ(cv::norm(frame.bgr, gen.RenderFrame(static_cast<int>(frame.index)), cv::NORM_INF), 0.0)
          << "frame " << frame.index;
    };
    tracks.push_back(TrackVideo(source, gen.TruthInImage(0), {}, options, observe, {},
                                &stats[static_cast<size_t>(threads - 1)], refit));
    EXPECT_EQ(next, static_cast<int64_t>(tracks.back().frames.size()));
  }
  ASSERT_EQ(tracks[0].frames.size(), tracks[1].frames.size());
  EXPECT_GT(stats[1].refits, 50);
  EXPECT_EQ(stats[0].refits, stats[1].refits);
  EXPECT_EQ(stats[0].tracked, stats[1].tracked);
  for (size_t k = 0; k < tracks[0].frames.size(); ++k) {
    const auto &a = tracks[0].frames[k], &b = tracks[1].frames[k];
    EXPECT_EQ(a.success, b.success) << k;
    EXPECT_EQ(a.confidence, b.confidence) << k;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      if (!a.success) break;
      ASSERT_EQ(a.shape[i].x(), b.shape[i].x()) << "frame " << k << " point " << i;
      ASSERT_EQ(a.shape[i].y(), b.shape[i].y()) << "frame " << k << " point " << i;
    }
  }
  TrackVideoOptions bad;
  bad.threads = 3;
  EXPECT_THROW(bad.Check(), Error);
}

}  // namespace
}  // namespace expcap::tracking
