// The tracker on generated faces with exact ground truth (samples::ClipGenerator): every
// expression, several people, head motion, sensor noise, lighting drift; started from the true
// first frame, with default options, i.e. with dlib fused on every frame (dlib itself is
// 3-7 % IOD off on these faces; the bias-corrected re-anchoring must keep the given convention),
// except that the first points are said to be skin points (GivenPoints::kSkin): the generator's
// truth is the material under each point. As features (the default for given points) the
// same clips are 1.52 % off (worst frame 6.4 %): dlib's error on these faces is imported.
// Goal (issue): mean NME under 1 % of the IOD, no frame over 5 %.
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
      EXPECT_LT(s.worst, 0.05) << "person " << person_id << " " << samples::ExpressionName(e);
      sum += s.mean;
      worst = std::max(worst, s.worst);
      ++clips;
    }
  }
  std::printf("all: mean NME %.3f%%, worst frame %.3f%%\n", 100 * sum / clips, 100 * worst);
  EXPECT_LT(sum / clips, 0.01);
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
