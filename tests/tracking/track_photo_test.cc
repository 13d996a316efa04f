// The tracker on generated clips of photographed faces (samples::MakePhotoPerson, issue 7): the
// first frames of three real clips (shared data; skipped when absent) with dlib's points there as
// the photo's points, then expressions, blinks, talking, head motion, motion blur, sensor noise and
// lighting drift. The skin is real and the truth exact (the photographed skin under each point
// moves with the point), which the drawn faces cannot give: dlib reads those 3.8-5.5 % IOD off.
// Measured on the 16 clips of bench/compare.sh's `photos` part (640x480, 150 frames): from the true
// first frame 0.98 % mean, `--init auto` 1.61 %, dlib per frame 1.79 % (bench/README.md, session 12);
// with 20-degree turns as well 1.44 / 3.04 / 3.21 % (the second test here: 1.31 / 2.88 %).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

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

struct PhotoClipScore {
  std::string name;
  testing::TruthScore given, from_auto;
  double first_nme = 0;  // dlib's own error on the first frame: where --init auto starts
};

// The first frames of three real clips as photos, happiness and surprise each, with blinks,
// talking, head motion, motion blur, noise and lighting drift, and out-of-plane turns of up to
// `yaw_deg`; each clip tracked from its true first frame (skin points) and from --init auto.
std::vector<PhotoClipScore> TrackPhotoClips(double yaw_deg, FaceLandmarkDetector& detector) {
  std::vector<PhotoClipScore> out;
  int id = 0;
  for (const char* name : {"cap13_edit2", "lp_d3", "lp_d9"}) {
    const auto video = expcap::testing::SharedDataDir() / "videos" / (std::string(name) + ".mp4");
    EXPECT_TRUE(std::filesystem::exists(video)) << video;
    capture::Frame frame;
    if (!capture::VideoReader::Open(video)->Read(&frame)) {
      ADD_FAILURE() << name << ": no first frame";
      continue;
    }
    const auto found = detector.DetectLargest(frame.bgr);
    if (!found) {
      ADD_FAILURE() << name << ": no face";
      continue;
    }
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
      o.yaw_deg = yaw_deg;
      o.seed = 100 + static_cast<uint64_t>(out.size());
      const samples::ClipGenerator gen(person, o);
      PhotoClipScore r;
      r.name = std::string(name) + " " + std::string(samples::ExpressionName(e));
      r.given = TrackAndScore(gen, gen.TruthInImage(0), detector);
      r.from_auto = TrackAndScore(gen, std::nullopt, detector);
      const auto first = detector.DetectLargest(gen.RenderFrame(0));
      EXPECT_TRUE(first.has_value()) << r.name;
      if (first) r.first_nme = landmarks::NormalizedMeanError(first->shape_in_image, gen.TruthInImage(0));
      std::printf("%-22s given %.2f %% (worst %.2f)  auto %.2f %% (worst %.2f)  dlib's first frame %.2f %%\n",
                  r.name.c_str(), 100 * r.given.mean, 100 * r.given.worst, 100 * r.from_auto.mean,
                  100 * r.from_auto.worst, 100 * r.first_nme);
      EXPECT_EQ(r.given.failed, 0) << r.name;
      EXPECT_EQ(r.from_auto.failed, 0) << r.name;
      out.push_back(r);
    }
  }
  return out;
}

struct Means {
  double given = 0, from_auto = 0;
};
Means MeansOf(const std::vector<PhotoClipScore>& clips) {
  Means m;
  for (const auto& c : clips) {
    m.given += c.given.mean / static_cast<double>(clips.size());
    m.from_auto += c.from_auto.mean / static_cast<double>(clips.size());
  }
  std::printf("mean of %zu clips: given %.2f %%, auto %.2f %%\n", clips.size(), 100 * m.given,
              100 * m.from_auto);
  return m;
}

TEST(TrackPhoto, RealSkinWithBlinksAndTalkingFollowsTheKnownMotion) {
  EXPCAP_REQUIRE_SHARED_DATA("videos/lp_d9.mp4");
  FaceLandmarkDetector detector;
  const std::vector<PhotoClipScore> clips = TrackPhotoClips(0.0, detector);
  ASSERT_EQ(clips.size(), 6u);
  for (const auto& c : clips) {
    // Measured (session 12): given 0.51-0.97 % a clip; auto 0.82-1.93 %, worst frame 5.02 %
    // (lp_d3's surprise, its brows). The given track stays nearer the truth than the auto one:
    // it keeps to the skin, the auto one to dlib's features.
    EXPECT_LT(c.given.mean, 0.013) << c.name;
    EXPECT_LT(c.given.worst, 0.04) << c.name;
    EXPECT_LT(c.from_auto.mean, 0.025) << c.name;
    EXPECT_LT(c.from_auto.worst, 0.07) << c.name;
    EXPECT_LT(c.given.mean, c.from_auto.mean) << c.name;
  }
  // The goal for generated clips, met on these real-skin clips without head turns:
  // from the true first frame under 1 % (0.77 %).
  const Means m = MeansOf(clips);
  EXPECT_LT(m.given, 0.01);
  EXPECT_LT(m.from_auto, 0.018);  // 1.37 %
}

// The same clips with 20-degree head turns (the eyeballs turning with the head, the skin check
// keeping dlib's misplaced points out): the issue's < 1 % is not met here (bench/README.md,
// sessions 12-13: the eye corners and the nose tip, whose depth differs most from their
// neighbours', are read off by the blocks and by dlib alike), but the given track stays well below
// the auto one on every clip, and no frame is lost. Measured (session 13's eyeballs): given
// 1.01-1.66 % a clip (mean 1.30 %, worst frame 4.15 %), auto 2.04-3.69 % (2.87 %).
TEST(TrackPhoto, RealSkinTurningStaysNearerTheTruthThanDlibsFeatures) {
  EXPCAP_REQUIRE_SHARED_DATA("videos/lp_d9.mp4");
  FaceLandmarkDetector detector;
  const std::vector<PhotoClipScore> clips = TrackPhotoClips(20.0, detector);
  ASSERT_EQ(clips.size(), 6u);
  for (const auto& c : clips) {
    EXPECT_LT(c.given.mean, 0.02) << c.name;
    EXPECT_LT(c.given.worst, 0.05) << c.name;
    EXPECT_LT(c.given.mean, c.from_auto.mean) << c.name;
  }
  const Means m = MeansOf(clips);
  EXPECT_LT(m.given, 0.016);
}

}  // namespace
}  // namespace expcap::tracking
