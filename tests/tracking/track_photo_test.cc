// The tracker on generated clips of photographed faces (samples::MakePhotoPerson, issue 7): the
// first frames of three real clips (shared data; skipped when absent) with dlib's points there as
// the photo's points, then expressions, blinks, talking, head motion, motion blur, sensor noise and
// lighting drift. The skin is real and the truth exact (the photographed skin under each point
// moves with the point), which the drawn faces cannot give: dlib reads those 3.8-5.5 % IOD off.
// Measured on the 16 clips of bench/compare.sh's `photos` part (640x480, 150 frames): from the true
// first frame 1.05 % mean, `--init auto` 1.66 %, dlib per frame 1.82 % (bench/README.md, session 11);
// with 20-degree turns as well 1.96 / 3.10 / 3.27 %, which this test leaves to the bench.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>

#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/compare.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "synthetic_source.h"
#include "test_support.h"

namespace expcap::tracking {
namespace {

// Default options, the given first points being skin points (GivenPoints::kSkin): the truth is
// the photographed skin under each point. As features (the default for given points) the bench's
// blinking clips are 1.45 % off instead of 1.05 % (bench/README.md, session 12).
TrackVideoOptions SkinPoints() {
  TrackVideoOptions o;
  o.given_points = GivenPoints::kSkin;
  return o;
}

// Tracks the clip from `first` (or --init auto when absent) and scores every frame against the
// truth (NME: mean point distance / the truth's outer-eye-corner distance).
testing::TruthScore TrackAndScore(const samples::ClipGenerator& gen,
                    const std::optional<landmarks::Shape>& first, FaceLandmarkDetector& detector) {
  testing::GeneratorSource source(gen);
  TrackVideoStats stats;
  const landmarks::ShapeSequence track = TrackVideo(
      source, first,
      [&](const cv::Mat& bgr, const std::optional<landmarks::Shape>& last) {
        return Redetect(detector, bgr, last);
      },
      SkinPoints(), {}, {}, &stats,
      [&](const cv::Mat& bgr, const cv::Rect& box) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, box).shape_in_image;
      });
  EXPECT_EQ(static_cast<int>(track.frames.size()), gen.num_frames());
  return testing::ScoreAgainstTruth(track, gen);
}

TEST(TrackPhoto, RealSkinWithBlinksAndTalkingFollowsTheKnownMotion) {
  EXPCAP_REQUIRE_SHARED_DATA("videos/lp_d9.mp4");
  FaceLandmarkDetector detector;
  double given_sum = 0, auto_sum = 0, first_sum = 0;
  int clips = 0;
  int id = 0;
  for (const char* name : {"cap13_edit2", "lp_d3", "lp_d9"}) {
    const auto video = expcap::testing::SharedDataDir() / "videos" / (std::string(name) + ".mp4");
    ASSERT_TRUE(std::filesystem::exists(video)) << video;
    capture::Frame frame;
    ASSERT_TRUE(capture::VideoReader::Open(video)->Read(&frame));
    const auto found = detector.DetectLargest(frame.bgr);
    ASSERT_TRUE(found.has_value()) << name;
    const samples::Person person =
        samples::MakePhotoPerson(id++, 11, frame.bgr, found->shape_in_image, 100.0, name);
    for (samples::Expression e : {samples::Expression::kHappiness, samples::Expression::kSurprise}) {
      samples::ClipOptions o;
      o.expression = e;
      o.width = 480;
      o.height = 360;
      o.iod_px = 90;
      o.frames = 90;
      o.head = {9, 4, 0.03, 3.0};  // synth's default head motion at IOD 90
      o.noise_sigma = 2;
      o.lighting_drift = 0.3;
      o.blink_every_s = 2;
      o.talk = 0.15;
      o.motion_blur = 0.5;
      o.seed = 100 + static_cast<uint64_t>(clips);
      const samples::ClipGenerator gen(person, o);
      const testing::TruthScore given = TrackAndScore(gen, gen.TruthInImage(0), detector);
      const testing::TruthScore from_auto = TrackAndScore(gen, std::nullopt, detector);
      // dlib's own error on the first frame: where --init auto starts.
      const auto first = detector.DetectLargest(gen.RenderFrame(0));
      ASSERT_TRUE(first.has_value()) << name;
      const double first_nme = landmarks::NormalizedMeanError(first->shape_in_image, gen.TruthInImage(0));
      std::printf("%-12s %-9s given %.2f %% (worst %.2f)  auto %.2f %% (worst %.2f)  dlib's first frame %.2f %%\n",
                  name, std::string(samples::ExpressionName(e)).c_str(), 100 * given.mean,
                  100 * given.worst, 100 * from_auto.mean, 100 * from_auto.worst, 100 * first_nme);
      EXPECT_EQ(given.failed, 0) << name;
      EXPECT_EQ(from_auto.failed, 0) << name;
      // Measured (2026-12-24): given 0.53-1.01 % a clip, worst frame 2.78 %; auto 0.82-1.93 %,
      // worst frame 5.02 % (lp_d3's surprise, its brows). The given track stays nearer the truth
      // than the auto one: it keeps the first frame's convention, the auto one dlib's.
      EXPECT_LT(given.mean, 0.013) << name << " " << samples::ExpressionName(e);
      EXPECT_LT(given.worst, 0.04) << name << " " << samples::ExpressionName(e);
      EXPECT_LT(from_auto.mean, 0.025) << name << " " << samples::ExpressionName(e);
      EXPECT_LT(from_auto.worst, 0.07) << name << " " << samples::ExpressionName(e);
      EXPECT_LT(given.mean, from_auto.mean) << name << " " << samples::ExpressionName(e);
      given_sum += given.mean;
      auto_sum += from_auto.mean;
      first_sum += first_nme;
      ++clips;
    }
  }
  std::printf("mean of %d clips: given %.2f %%, auto %.2f %%, dlib's first frames %.2f %%\n", clips,
              100 * given_sum / clips, 100 * auto_sum / clips, 100 * first_sum / clips);
  // The goal for generated clips, met on these real-skin clips without head turns:
  // from the true first frame under 1 % (0.78 %).
  EXPECT_LT(given_sum / clips, 0.01);
  EXPECT_LT(auto_sum / clips, 0.018);  // 1.37 %
}

}  // namespace
}  // namespace expcap::tracking
