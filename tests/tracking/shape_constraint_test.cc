// The block tracker's shape constraint (BlockTrackerOptions::shape_tolerance_iod: the 59-point
// shape model bounds how far a matched point may be from the closest plausible face) and its
// loss on a cut (max_frame_scale_change), on generated faces with exact ground truth that turn
// 20 degrees out of plane, blink, talk and are motion-blurred: what makes the blocks drift; and
// the fit's offset that follows dlib's changing error on them (RefitBiasOptions::follow_rate).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "expcap/base/error.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/block_tracker.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/tracking/track_video.h"
#include "synthetic_source.h"

namespace expcap::tracking {
namespace {

samples::ClipOptions TurningTalkingClip(samples::Expression e, uint64_t seed) {
  samples::ClipOptions o;
  o.expression = e;
  o.width = 400;
  o.height = 320;
  o.iod_px = 80;
  o.frames = 60;
  o.yaw_deg = 20;
  o.blink_every_s = 1.0;
  o.talk = 0.15;
  o.motion_blur = 0.5;
  o.seed = seed;
  return o;
}

// A blocks-alone track (no fit) from the true first frame.
testing::TruthScore BlocksAlone(const samples::ClipGenerator& gen, double shape_tolerance_iod) {
  TrackVideoOptions options;
  options.refit_every = 0;
  options.tracker.shape_tolerance_iod = shape_tolerance_iod;
  testing::GeneratorSource source(gen);
  const landmarks::ShapeSequence track = TrackVideo(source, gen.TruthInImage(0), {}, options);
  EXPECT_EQ(static_cast<int>(track.frames.size()), gen.num_frames());
  return testing::ScoreAgainstTruth(track, gen);
}

// The blocks alone slide off the lower lip as the mouth opens, and along the jaw as the head
// turns (measured with `expcap synth --yaw 20 --blink-every 2 --talk 0.15 --motion-blur 0.5`:
// 5-6 % IOD mean on six clips, lower-lip and jaw points 10-20 % off within 10 frames). The model
// bound keeps each frame a face, and the templates restarted from it do not carry the slide on.
TEST(ShapeConstraint, BlocksDriftLessOnTurningTalkingBlinkingFaces) {
  double sum_off = 0, sum_on = 0;
  int clips = 0;
  for (int person_id = 0; person_id < 2; ++person_id) {
    const samples::Person person = samples::MakePerson(person_id, 2000 + person_id, 80.0);
    for (samples::Expression e : {samples::Expression::kHappiness, samples::Expression::kSurprise}) {
      const samples::ClipGenerator gen(person, TurningTalkingClip(e, 11 + person_id));
      const testing::TruthScore off = BlocksAlone(gen, 0.0);
      const testing::TruthScore on = BlocksAlone(gen, BlockTrackerOptions{}.shape_tolerance_iod);
      std::printf("person %d %-9s blocks alone: mean NME %.2f%% (%lld lost) without the model, "
                  "%.2f%% (%lld lost) with\n",
                  person_id, std::string(samples::ExpressionName(e)).c_str(), 100 * off.mean,
                  static_cast<long long>(off.failed), 100 * on.mean,
                  static_cast<long long>(on.failed));
      EXPECT_LT(on.mean, off.mean) << "person " << person_id << " " << samples::ExpressionName(e);
      EXPECT_LE(on.failed, off.failed) << "person " << person_id << " " << samples::ExpressionName(e);
      sum_off += off.mean;
      sum_on += on.mean;
      ++clips;
    }
  }
  std::printf("mean: %.2f%% without, %.2f%% with the shape model\n", 100 * sum_off / clips,
              100 * sum_on / clips);
  EXPECT_LT(sum_on, 0.75 * sum_off);
}

// A cut in an edited clip: the next frame shows the face 60 % larger. The inner eye corners'
// distance jumps from one frame to the next by more than a head can come closer in 40 ms
// (max_frame_scale_change): the frame is lost (the video driver re-detects the face) instead of
// being matched against the previous shot's templates.
TEST(ShapeConstraint, CutToALargerFaceIsLost) {
  samples::ClipOptions o = TurningTalkingClip(samples::Expression::kHappiness, 21);
  o.yaw_deg = 0;
  o.width = 480;
  o.height = 400;
  o.frames = 10;
  const samples::ClipGenerator a(samples::MakePerson(0, 3000, 80.0), o);
  for (double larger : {1.0, 1.6}) {
    samples::ClipOptions ob = o;
    ob.iod_px = 80 * larger;
    const samples::ClipGenerator b(samples::MakePerson(0, 3000, 80.0 * larger), ob);
    for (double limit : {0.25, 10.0}) {
      BlockTrackerOptions options;
      options.max_frame_scale_change = limit;
      options.reference_search = 32;  // the eye corners can be found at the new size
      BlockTracker tracker(options);
      tracker.Start(a.RenderFrame(0), a.TruthInImage(0));
      ASSERT_TRUE(tracker.Track(a.RenderFrame(1)).success);
      const TrackStep cut = tracker.Track(b.RenderFrame(2));
      std::printf("face x%.1f, frame-to-frame scale limit %.2f: %s\n", larger, limit,
                  cut.success ? "tracked" : "lost");
      // The same shot goes on either way; the cut is lost only because of the limit (without
      // it the previous shot's templates find something near the old points).
      if (larger == 1.0 || limit > 1.0) {
        EXPECT_TRUE(cut.success) << "x" << larger << ", limit " << limit;
      } else {
        EXPECT_FALSE(cut.success);
      }
    }
  }
}

// A head that comes towards the camera and goes back (the face's size swings between 0.6x and
// 1.4x of its size at rest; the first frame is wherever the swing's phase puts it): the
// stabilised frame scales every image to the first frame's size, so the first-frame templates
// match at any of these sizes, and the track is not lost because the face is smaller or larger
// than it was (BlockTrackerOptions::max_scale_change; cap12_edit's face shrinks to 0.7x of its
// first frame's for most of the clip: with the old bound of 1.4x either way it was lost and
// re-detected 51 times). Blocks alone from the true first frame, so only the loss rules and the
// matching are tested.
TEST(ShapeConstraint, FaceComingCloserAndGoingAwayStaysTracked) {
  samples::ClipOptions o;
  o.expression = samples::Expression::kHappiness;
  o.width = 400;
  o.height = 360;
  o.iod_px = 60;
  o.frames = 100;
  o.head.scale = 0.3;
  o.head.period_s = 3;  // the size's swing takes 1.7 x period_s = 5.1 s: up to 1.5 % a frame
  o.head.translation_px = 6;
  o.head.rotation_deg = 3;
  o.noise_sigma = 2;
  for (uint64_t seed : {31, 32, 33, 34, 35, 36}) {
    o.seed = seed;
    const samples::ClipGenerator gen(
        samples::MakePerson(static_cast<int>(seed), 4000 + seed, 60.0), o);
    const double iod0 = gen.TruthInImage(0).InterOcularDistance();
    double smallest = 1e9, largest = 0;
    for (int k = 0; k < gen.num_frames(); ++k) {
      const double r = gen.TruthInImage(k).InterOcularDistance() / iod0;
      smallest = std::min(smallest, r);
      largest = std::max(largest, r);
    }
    // The clip goes past the old bound (1 / 1.4 or 1.4) on at least one side.
    ASSERT_TRUE(smallest < 1 / 1.45 || largest > 1.45) << smallest << " " << largest;
    for (double bound : {BlockTrackerOptions{}.max_scale_change, 0.4}) {
      BlockTrackerOptions options;
      options.max_scale_change = bound;
      BlockTracker tracker(options);
      tracker.Start(gen.RenderFrame(0), gen.TruthInImage(0));
      int tracked = 1;
      double sum = 0, worst = 0;
      for (int k = 1; k < gen.num_frames(); ++k) {
        const TrackStep step = tracker.Track(gen.RenderFrame(k));
        if (!step.success) break;
        ++tracked;
        const double e = landmarks::NormalizedMeanError(step.shape_in_image, gen.TruthInImage(k));
        sum += e;
        worst = std::max(worst, e);
      }
      std::printf("seed %d, face %.2fx-%.2fx its first size, bound %.1f: %d of %d frames tracked, "
                  "mean NME %.2f%%, worst %.2f%%\n",
                  static_cast<int>(seed), smallest, largest, bound, tracked, gen.num_frames(),
                  100 * sum / std::max(1, tracked - 1), 100 * worst);
      if (bound == BlockTrackerOptions{}.max_scale_change) {
        EXPECT_EQ(tracked, gen.num_frames()) << "seed " << seed;
        // (Person 32's error is 2.2 % from the start, before the face is 1.4x its size.)
        EXPECT_LT(sum / (tracked - 1), 0.025) << "seed " << seed;
        EXPECT_LT(worst, 0.05) << "seed " << seed;
      } else {
        EXPECT_LT(tracked, gen.num_frames()) << "seed " << seed << ": the old bound loses it";
      }
    }
  }
}

// A fused track (dlib's fit on every frame) from the true first frame: per frame the NME, or
// -1 when the frame was lost.
std::vector<double> Fused(const samples::ClipGenerator& gen, const TrackVideoOptions& options,
                          FaceLandmarkDetector& detector) {
  testing::GeneratorSource source(gen);
  const landmarks::ShapeSequence track = TrackVideo(
      source, gen.TruthInImage(0), {}, options, {}, {}, nullptr,
      [&](const cv::Mat& bgr, const cv::Rect& box) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, box).shape_in_image;
      });
  EXPECT_EQ(static_cast<int>(track.frames.size()), gen.num_frames());
  std::vector<double> nme;
  for (const auto& r : track.frames) {
    nme.push_back(r.success ? landmarks::NormalizedMeanError(
                                  r.shape, gen.TruthInImage(static_cast<int>(r.frame_index)))
                            : -1.0);
  }
  return nme;
}

// dlib's error on these faces is not a constant offset: it moves with the turn and the
// expression (its brows go 5-10 % IOD off the truth in a surprise). Given skin points
// (GivenPoints::kSkin, as the generator's truth is): where a point's first-frame template still
// matches it, the tracker is right and the fit's offset follows the disagreement
// (RefitBiasOptions::follow_rate); a fixed offset (0) imports the fit's changing error
// (session 12: 1.10-2.01 % following, 1.13-2.52 % fixed). Scored on the frames both tracks kept
// (until session 12's skin_fit_ncc_margin the surprise clips lost 20-37 of 60 frames with a
// fixed offset: the wide-open mouth with blur and a turn failed the match checks, and the face is
// not re-detected without a detector here; now none).
TEST(ShapeConstraint, FitOffsetFollowsTheFitsErrorWhereTheBlocksMatchTheirFirstFrame) {
  FaceLandmarkDetector detector;
  double sum_fixed = 0, sum_follow = 0;
  for (int person_id = 0; person_id < 2; ++person_id) {
    const samples::Person person = samples::MakePerson(person_id, 2000 + person_id, 80.0);
    for (samples::Expression e : {samples::Expression::kHappiness, samples::Expression::kSurprise}) {
      const samples::ClipGenerator gen(person, TurningTalkingClip(e, 11 + person_id));
      TrackVideoOptions follow;
      follow.given_points = GivenPoints::kSkin;  // the truth is skin
      TrackVideoOptions fixed = follow;
      fixed.tracker.refit_bias.follow_rate = 0;
      const std::vector<double> a = Fused(gen, fixed, detector);
      const std::vector<double> b = Fused(gen, follow, detector);
      ASSERT_EQ(a.size(), b.size());
      double mean_a = 0, mean_b = 0;
      int both = 0, lost_a = 0, lost_b = 0;
      for (size_t k = 0; k < a.size(); ++k) {
        lost_a += a[k] < 0;
        lost_b += b[k] < 0;
        if (a[k] < 0 || b[k] < 0) continue;
        mean_a += a[k];
        mean_b += b[k];
        ++both;
      }
      ASSERT_GT(both, 20);
      mean_a /= both;
      mean_b /= both;
      std::printf("person %d %-9s fused, on the %d frames both kept: mean NME %.2f%% with a fixed "
                  "offset (%d lost), %.2f%% following (%d lost)\n",
                  person_id, std::string(samples::ExpressionName(e)).c_str(), both, 100 * mean_a,
                  lost_a, 100 * mean_b, lost_b);
      EXPECT_LE(lost_b, lost_a);
      EXPECT_LT(mean_b, mean_a + 0.002) << "person " << person_id;
      sum_fixed += mean_a;
      sum_follow += mean_b;
    }
  }
  std::printf("mean: %.2f%% fixed, %.2f%% following\n", 25 * sum_fixed, 25 * sum_follow);
  EXPECT_LT(sum_follow, 0.85 * sum_fixed);
}

// `expcap track --init auto`'s path on a generated clip: first points and re-detections from
// dlib's detector (Redetect), fits from the tracker's boxes.
landmarks::ShapeSequence AutoTrack(const samples::ClipGenerator& gen, const TrackVideoOptions& options,
                                   FaceLandmarkDetector& detector) {
  testing::GeneratorSource source(gen);
  return TrackVideo(
      source, std::nullopt,
      [&](const cv::Mat& bgr, const std::optional<landmarks::Shape>& last) {
        return Redetect(detector, bgr, last);
      },
      options, {}, {}, nullptr,
      [&](const cv::Mat& bgr, const cv::Rect& box) -> std::optional<landmarks::Shape> {
        return detector.Refit(bgr, box).shape_in_image;
      });
}

// `expcap track --init auto` on a surprised face (brows up, mouth wide open) that talks, blinks
// and turns 20 degrees out of plane, as bench/compare.sh generates them (640x480, IOD 100 px,
// 150 frames), against dlib's detector and predictor on every frame: the fit on every frame
// starts from the box of the track's points (DlibBoxFromShape), and the predictor's output
// follows its box. With a box from the outer eye corners' distance (until session 9) the box
// shrank with the turn, the fit with it, and the next box with the fit: person 0's chin went
// into the mouth, 13 frames over 10 % from dlib per frame (worst 17.9 %, mean 4.31 %; person 2
// mean 3.73 %); with the box of the mean shape on the eyes and nose: 0 frames (worst 9.7 %, mean
// 2.46 %; person 2 3.18 %), and the box held too (fit_box_hold_iod): worst 9.45 %, mean 2.40 %
// (person 2 3.14 %).
// The frames are also scored against the generator's truth, the better reference: since session 13's
// eyeballs (samples/README.md) person 2's frame 82 is 10.00 % from dlib per frame, with the track
// 6.60 % and dlib 9.44 % from the truth. The track's worst frame against the truth is 7.92 % /
// 8.29 % (persons 0 / 2), dlib per frame's 12.3 / 11.1 %. So the folded chin (a frame more than
// 10 % off) is asserted against the truth, and the mean against dlib per frame (an auto track is
// dlib's features): 2.38 / 3.19 %.
TEST(ShapeConstraint, AutoTrackOfASurprisedTalkingTurningFaceStaysNearTheTruthAndDlib) {
  FaceLandmarkDetector detector;
  for (int person_id : {0, 2}) {
    samples::ClipOptions o;
    o.expression = samples::Expression::kSurprise;
    o.width = 640;
    o.height = 480;
    o.frames = 150;
    o.iod_px = 100;
    o.head.translation_px = 10;
    o.head.rotation_deg = 4;
    o.head.scale = 0.03;
    o.lighting_drift = 0.3;
    o.noise_sigma = 2;
    o.yaw_deg = 20;
    o.blink_every_s = 2;
    o.talk = 0.15;
    o.motion_blur = 0.5;
    const samples::ClipGenerator gen(samples::MakePerson(person_id, 1), o);
    const landmarks::ShapeSequence track = AutoTrack(gen, TrackVideoOptions{}, detector);
    ASSERT_EQ(static_cast<int>(track.frames.size()), gen.num_frames());
    int compared = 0, tracked = 0, over_truth = 0;
    double sum = 0, worst = 0, worst_truth = 0, worst_dlib_truth = 0;
    std::optional<cv::Rect> last_box;  // dlib per frame; DetectNear finds the whole pyramid's face
    for (const auto& r : track.frames) {
      const int k = static_cast<int>(r.frame_index);
      const cv::Mat bgr = gen.RenderFrame(k);
      const auto d = last_box ? detector.DetectNear(bgr, *last_box) : detector.DetectLargest(bgr);
      if (d) last_box = d->box;
      if (!r.success) continue;
      const landmarks::Shape truth = gen.TruthInImage(k);
      const double et = landmarks::NormalizedMeanError(r.shape, truth);
      ++tracked;
      worst_truth = std::max(worst_truth, et);
      over_truth += et > 0.10;
      if (!d) continue;
      const double e = landmarks::NormalizedMeanError(r.shape, d->shape_in_image);
      ++compared;
      sum += e;
      worst = std::max(worst, e);
      worst_dlib_truth = std::max(worst_dlib_truth,
                                  landmarks::NormalizedMeanError(d->shape_in_image, truth));
    }
    std::printf("person %d surprise, --init auto: %d frames; vs the truth worst %.2f%% (dlib per "
                "frame's %.2f%%), %d over 10%%; vs dlib per frame mean %.2f%%, worst %.2f%%\n",
                person_id, tracked, 100 * worst_truth, 100 * worst_dlib_truth, over_truth,
                100 * sum / std::max(1, compared), 100 * worst);
    EXPECT_EQ(tracked, gen.num_frames()) << "person " << person_id;
    EXPECT_GT(compared, 140);
    EXPECT_EQ(over_truth, 0) << "person " << person_id;
    EXPECT_LT(sum / compared, 0.035) << "person " << person_id;
  }
}

// A still face (no head motion, neutral, sensor noise only) tracked with `--init auto`: its
// points should not move. dlib's points follow their box, so a fit box that moves by a pixel with
// the blocks' noise moves the fused points with it; held while the points stay within
// fit_box_hold_iod, the box leaves the fits only the image's noise. Jitter = mean frame-to-frame
// motion of the 59 points over the IOD.
TEST(ShapeConstraint, HeldFitBoxSteadiesAStillFace) {
  FaceLandmarkDetector detector;
  double sum_held = 0, sum_free = 0;
  for (int person_id = 0; person_id < 3; ++person_id) {
    samples::ClipOptions o;
    o.expression = samples::Expression::kNeutral;
    o.width = 400;
    o.height = 320;
    o.iod_px = 70;
    o.frames = 50;
    o.noise_sigma = 3;
    o.seed = 60 + static_cast<uint64_t>(person_id);
    const samples::ClipGenerator gen(
        samples::MakePerson(person_id, 700 + static_cast<uint64_t>(person_id), 70.0), o);
    double jitter[2] = {0, 0};
    for (int held = 0; held < 2; ++held) {
      TrackVideoOptions options;
      if (!held) options.fit_box_hold_iod = 0;
      const landmarks::ShapeSequence track = AutoTrack(gen, options, detector);
      ASSERT_EQ(static_cast<int>(track.frames.size()), gen.num_frames());
      // bench/vs_reference.py's jitter: the second difference of the stable points (eye corners,
      // nose bottom, top of the nose bridge) over the IOD.
      constexpr int kStable[] = {35, 38, 41, 44, 32, 27};
      int n = 0;
      for (size_t k = 1; k + 1 < track.frames.size(); ++k) {
        const auto& a = track.frames[k - 1];
        const auto& b = track.frames[k];
        const auto& c = track.frames[k + 1];
        if (!a.success || !b.success || !c.success) continue;
        double d = 0;
        for (int i : kStable) d += (b.shape[i] - 0.5 * (a.shape[i] + c.shape[i])).norm();
        jitter[held] += d / 6 / gen.TruthInImage(static_cast<int>(k)).InterOcularDistance();
        ++n;
      }
      ASSERT_GT(n, 40);
      jitter[held] /= n;
    }
    std::printf("person %d still: jitter %.3f%% IOD with the box held, %.3f%% without\n",
                person_id, 100 * jitter[1], 100 * jitter[0]);
    EXPECT_LT(jitter[1], jitter[0]) << "person " << person_id;
    sum_held += jitter[1];
    sum_free += jitter[0];
  }
  // Measured: 0.269 / 0.400 / 0.842 % held, 0.364 / 0.418 / 0.959 % not (the real clips' still
  // stretches: cap13 0.248 -> 0.231 %, lp_d6 0.320 -> 0.277 %, tracking/README.md).
  EXPECT_LT(sum_held, 0.9 * sum_free);
}

TEST(ShapeConstraint, BadOptionsAreRefused) {
  BlockTrackerOptions o;
  o.shape_tolerance_iod = -0.01;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.shape_tolerance_iod = 1.0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.max_frame_scale_change = 0;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.refit_bias.follow_rate = 1.5;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.refit_bias.follow_min_ncc = 2;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  EXPECT_NO_THROW(o.Check());
  EXPECT_GT(TrackerShapeModel().pca().num_components(), 10);
  EXPECT_EQ(TrackerShapeModel().num_points(), landmarks::kNumPoints);
}

}  // namespace
}  // namespace expcap::tracking
