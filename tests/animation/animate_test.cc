// Expressions on caricatures (paper 6.3): own motion reproduced, motion scaled with the
// exaggeration, extrapolation past the apex, head motion.
#include "expcap/animation/animate.h"

#include <cmath>
#include <numbers>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "expcap/averaging/retarget.h"
#include "expcap/base/error.h"
#include "expcap/caricature/constraints.h"
#include "expcap/normalize/motion.h"
#include "test_faces.h"

namespace expcap::animation {
namespace {

using landmarks::Affine2d;
using landmarks::Part;
using landmarks::Shape;
using testing::MaxDistance;
using testing::RampExpression;
using testing::StretchPart;

Affine2d Similarity(double scale, double degrees, double tx, double ty) {
  const double a = degrees * std::numbers::pi / 180.0;
  Affine2d t;
  t << scale * std::cos(a), -scale * std::sin(a), tx, scale * std::sin(a), scale * std::cos(a), ty;
  return t;
}

// A face in an image: a generated person's canonical face placed by a similarity.
struct Placed {
  Shape in_canonical;
  Affine2d image_from_canonical;
  Shape in_image() const { return landmarks::Apply(image_from_canonical, in_canonical); }
};

Placed PlacedFace(int id, uint64_t seed) {
  return {testing::CanonicalFace(id, seed), Similarity(180.0, 12.0, 320, 240)};
}

TEST(Animate, OnARealFaceBothRulesAreRetarget) {
  // The same face as reference and caricature: part-size ratios are all 1, so the default rule
  // changes nothing `expcap retarget` does (issue 9: the real-face figure must not get worse).
  const Placed face = PlacedFace(1, 10);
  const auto expression = RampExpression(samples::Expression::kHappiness, 21, 10,
                                         testing::CanonicalFace(7, 70));
  for (MotionRule rule : {MotionRule::kPartSize, MotionRule::kUniform}) {
    AnimateOptions o;
    o.scaling.rule = rule;
    o.scaling.gain = 1.7;
    o.adjust = false;  // retarget has no constraints; the motion itself is what is compared
    o.extrapolation = 0.5;
    o.num_frames = 30;
    const Animation a = Animate(expression, face.in_image(), face.in_image(), o);
    averaging::RetargetOptions r;
    r.gain = 1.7;
    r.extrapolation = 0.5;
    r.num_frames = 30;
    const auto expected = averaging::Retarget(expression, face.in_image(), r);
    ASSERT_EQ(a.frames.size(), expected.frames.size());
    EXPECT_DOUBLE_EQ(a.fps, expected.meta.fps);
    for (size_t k = 0; k < a.frames.size(); ++k) {
      EXPECT_LT(MaxDistance(a.frames[k].in_image, expected.frames[k].shape), 1e-9) << k;
    }
  }
}

// An average's few frames over its mean segment (21 over 1.6 s: 12.5 fps) come out at min_fps,
// and a rate asked for resamples: the duration is kept either way, and each output frame shows the
// expression at its own time (the same as resampling the retarget to that many frames).
TEST(Animate, ARateResamplesKeepingTheDuration) {
  const Placed face = PlacedFace(2, 20);
  auto expression = RampExpression(samples::Expression::kSurprise, 21, 10, testing::CanonicalFace(7, 70));
  expression.fps = 12.5;  // 20 intervals: 1.6 s
  struct Case {
    double fps, min_fps;
    int frames;  // expected
    double rate;
  };
  for (const Case& c : {Case{0, 25, 41, 25.0}, Case{30, 25, 49, 30.0}, Case{0, 0, 21, 12.5},
                        Case{10, 0, 17, 10.0}, Case{12.5, 0, 21, 12.5}}) {
    AnimateOptions o;
    o.adjust = false;
    o.fps = c.fps;
    o.min_fps = c.min_fps;
    const Animation a = Animate(expression, face.in_image(), face.in_image(), o);
    ASSERT_EQ(static_cast<int>(a.frames.size()), c.frames) << c.fps << " " << c.min_fps;
    EXPECT_DOUBLE_EQ(a.fps, c.rate);
    EXPECT_NEAR((c.frames - 1) / a.fps, 1.6, 1e-9);  // the duration
    EXPECT_EQ(a.own_frames, 21);
    averaging::RetargetOptions r;
    r.num_frames = c.frames;
    const auto expected = averaging::Retarget(expression, face.in_image(), r);
    for (size_t k = 0; k < a.frames.size(); ++k) {
      EXPECT_LT(MaxDistance(a.frames[k].in_image, expected.frames[k].shape), 1e-9) << k;
    }
    // The expression's own frame j (at j / 12.5 s) maps to the output frame nearest that time
    // (how --sheet-frames finds its frames), and back.
    for (int j = 0; j < a.own_frames; ++j) {
      const int k = a.OutputFrameOf(j);
      ASSERT_GE(k, 0);
      ASSERT_LT(k, c.frames);
      EXPECT_LE(std::abs(k / a.fps - j / 12.5), 0.5 / a.fps + 1e-9) << c.fps << " " << j;
      EXPECT_NEAR(a.OwnFrameAt(k), j, 0.5 * 12.5 / a.fps + 1e-9) << c.fps << " " << j;
    }
    EXPECT_EQ(a.OutputFrameOf(a.own_frames - 1), c.frames - 1);
    EXPECT_EQ(a.OutputFrameOf(1000), c.frames - 1);  // clamped
    EXPECT_DOUBLE_EQ(a.OwnFrameAt(c.frames - 1), 20.0);
  }
  // A recording at 25 fps is left frame for frame by the floor.
  expression.fps = 25;
  AnimateOptions o;
  o.adjust = false;
  o.min_fps = 25;
  EXPECT_EQ(Animate(expression, face.in_image(), face.in_image(), o).frames.size(), 21u);
}

// Mouth-corner motion of the apex frame, in the caricature's canonical frame.
Eigen::Vector2d CornerMotion(const Animation& a, int apex) {
  return a.frames[static_cast<size_t>(apex)].in_canonical[landmarks::kMouthCornerRight] -
         a.caricature_in_canonical[landmarks::kMouthCornerRight];
}

TEST(Animate, WideMouthSmilesWiderNarrowMouthNarrower) {
  const Placed face = PlacedFace(2, 20);
  const auto smile = RampExpression(samples::Expression::kHappiness, 21, 10, face.in_canonical);
  const Eigen::Vector2d d = smile.mean_displacement[10][landmarks::kMouthCornerRight];
  ASSERT_GT(std::abs(d.x()), 0.02);  // the smile does pull the corner out
  auto caricature = [&](double sx, double sy) {
    return landmarks::Apply(face.image_from_canonical,
                            StretchPart(face.in_canonical, Part::kMouth, sx, sy));
  };
  const PartSizes ref = MeasureParts(face.in_canonical);
  const auto m = static_cast<size_t>(Part::kMouth);
  Eigen::Vector2d motion[2];
  const double stretch[2] = {1.5, 0.6};
  for (int c = 0; c < 2; ++c) {
    const Shape car = caricature(stretch[c], stretch[c]);
    const Animation a = Animate(smile, face.in_image(), car, {});
    motion[c] = CornerMotion(a, 10);
    // The rule: the corner's displacement as a fraction of the reference's mouth width and
    // height, played as the same fraction of the caricature's (both in canonical units; the
    // stretch leaves the triangle, hence the canonical frame, unchanged).
    const PartSizes sizes = MeasureParts(landmarks::Apply(
        normalize::TriangleCanonicalFromImage(car), car));
    EXPECT_NEAR(motion[c].x(), d.x() * sizes[m].width / ref[m].width, 1e-9);
    EXPECT_NEAR(motion[c].y(), d.y() * sizes[m].height / ref[m].height, 1e-9);
    EXPECT_NEAR(motion[c].x() / d.x(), stretch[c], 0.02 * stretch[c]);
    // Parts left alone move exactly as recorded.
    const Eigen::Vector2d brow = a.frames[10].in_canonical[19] - a.caricature_in_canonical[19];
    EXPECT_LT((brow - smile.mean_displacement[10][19]).norm(), 1e-12);
  }
  // Wide against narrow: 1.5 / 0.6 = 2.5 times the corner motion.
  EXPECT_NEAR(motion[0].x() / motion[1].x(), 2.5, 0.05);
}

TEST(Animate, SmallEyeOpensLessInSurprise) {
  const Placed face = PlacedFace(3, 30);
  const auto surprise = RampExpression(samples::Expression::kSurprise, 21, 10, face.in_canonical);
  const Shape small_eye = landmarks::Apply(
      face.image_from_canonical, StretchPart(face.in_canonical, Part::kEyeRight, 1.0, 0.5));
  const Animation real = Animate(surprise, face.in_image(), face.in_image(), {});
  const Animation car = Animate(surprise, face.in_image(), small_eye, {});
  const int lid = landmarks::PartPoints(Part::kEyeRight)[1];
  const double real_lift = real.frames[10].in_canonical[lid].y() - real.caricature_in_canonical[lid].y();
  const double car_lift = car.frames[10].in_canonical[lid].y() - car.caricature_in_canonical[lid].y();
  ASSERT_LT(real_lift, -0.005);  // the upper lid goes up (canonical y points down)
  EXPECT_NEAR(car_lift / real_lift, 0.5, 0.03);
}

// A generated person's recording with exact truth, normalised.
struct Recording {
  landmarks::ShapeSequence truth;
  normalize::Motion motion;
  averaging::Expression own;
};

Recording Record(samples::Expression e, const samples::HeadMotion& head) {
  samples::ClipOptions o;
  o.expression = e;
  o.frames = 40;
  o.head = head;
  const samples::ClipGenerator clip(samples::MakePerson(4, 40), o);
  Recording r;
  r.truth = clip.TruthSequence();
  // The tracker's stabilising transforms, exact: frame k's image into frame 0's.
  for (size_t k = 0; k < r.truth.frames.size(); ++k) {
    r.truth.frames[k].stabilized_from_image = landmarks::Compose(
        clip.ImageFromFace(0), landmarks::Inverse(clip.ImageFromFace(static_cast<int>(k))));
  }
  r.motion = normalize::ComputeMotion(r.truth, {});
  r.own = ExpressionFromMotion(r.motion, "own");
  return r;
}

TEST(Animate, OwnMotionOnOwnFaceReproducesTheNormalisedTrack) {
  // Head moving, turning and scaling: without head motion the result is the normalised track
  // mapped back by the neutral frame's transform (issue 9: within 1e-6 IOD).
  samples::HeadMotion head;
  head.translation_px = 25;
  head.rotation_deg = 10;
  head.scale = 0.08;
  const Recording r = Record(samples::Expression::kHappiness, head);
  const Shape neutral = r.truth.frames[static_cast<size_t>(r.motion.neutral_index)].shape;
  const Animation a = Animate(r.own, neutral, neutral, {});
  ASSERT_EQ(a.frames.size(), r.truth.frames.size());
  const Affine2d image_from_canonical = landmarks::Inverse(
      r.motion.frames[static_cast<size_t>(r.motion.neutral_index)].canonical_from_image);
  const double iod = neutral.InterOcularDistance();
  for (int k = 0; k < r.motion.num_frames(); ++k) {
    const Shape expected = landmarks::Apply(image_from_canonical, r.motion.ShapeInCanonical(k));
    EXPECT_LT(MaxDistance(a.frames[static_cast<size_t>(k)].in_image, expected) / iod, 1e-6) << k;
  }
}

TEST(Animate, OwnHeadMotionReproducesTheTrack) {
  // Translation and roll only (the head motion carried over): with head_motion 1 the animation
  // is the recording itself, from the motion's transforms and from the tracker's alike.
  samples::HeadMotion head;
  head.translation_px = 30;
  head.rotation_deg = 12;
  const Recording r = Record(samples::Expression::kAnger, head);
  const Shape neutral = r.truth.frames[0].shape;
  const double iod = neutral.InterOcularDistance();
  const HeadMotion from_motion = HeadMotionFromMotion(r.motion);
  const HeadMotion from_track = HeadMotionFromTrack(r.truth, r.motion.neutral_index);
  for (const HeadMotion* h : {&from_motion, &from_track}) {
    AnimateOptions o;
    o.head_motion = 1;
    const Animation a = Animate(r.own, neutral, neutral, o, h);
    for (size_t k = 0; k < a.frames.size(); ++k) {
      EXPECT_LT(MaxDistance(a.frames[k].in_image, r.truth.frames[k].shape) / iod, 1e-6) << k;
      // The head alone, in image coordinates: it carries the neutral's eye corners (which anger
      // leaves in place) to where the recording has them.
      const Shape carried = landmarks::Apply(a.frames[k].head_in_image, neutral);
      for (int i : {landmarks::kOuterEyeCornerLeft, landmarks::kOuterEyeCornerRight}) {
        EXPECT_LT((carried[i] - r.truth.frames[k].shape[i]).norm() / iod, 1e-6) << k;
      }
    }
  }
}

TEST(Animate, OwnHeadMotionWithScaleReproducesTheTrack) {
  // A head that also comes closer and goes away (scale +-8 %): with head_motion 1 the animation
  // is the recording; with head_scale off, every frame keeps the neutral's size.
  samples::HeadMotion head;
  head.translation_px = 20;
  head.rotation_deg = 8;
  head.scale = 0.08;
  const Recording r = Record(samples::Expression::kSurprise, head);
  const Shape neutral = r.truth.frames[0].shape;
  const double iod = neutral.InterOcularDistance();
  const HeadMotion from_motion = HeadMotionFromMotion(r.motion);
  const HeadMotion from_track = HeadMotionFromTrack(r.truth, r.motion.neutral_index);
  double largest_scale_change = 0;
  for (const HeadMotion* h : {&from_motion, &from_track}) {
    AnimateOptions o;
    o.head_motion = 1;
    const Animation a = Animate(r.own, neutral, neutral, o, h);
    o.head_scale = false;
    const Animation b = Animate(r.own, neutral, neutral, o, h);
    ASSERT_EQ(a.frames.size(), r.truth.frames.size());
    for (size_t k = 0; k < a.frames.size(); ++k) {
      EXPECT_LT(MaxDistance(a.frames[k].in_image, r.truth.frames[k].shape) / iod, 1e-6) << k;
      const double s = std::sqrt(std::abs(a.frames[k].head_in_image.leftCols<2>().determinant()));
      const double s0 = std::sqrt(std::abs(a.frames[0].head_in_image.leftCols<2>().determinant()));
      largest_scale_change = std::max(largest_scale_change, std::abs(s / s0 - 1));
      EXPECT_NEAR(std::sqrt(std::abs(b.frames[k].head_in_image.leftCols<2>().determinant())), s0, 1e-9 * s0) << k;
    }
  }
  EXPECT_GT(largest_scale_change, 0.04);  // the recording's scale did change, and was carried
}

double EyeLineAngle(const Shape& s) {
  const Eigen::Vector2d v = s[landmarks::kOuterEyeCornerRight] - s[landmarks::kOuterEyeCornerLeft];
  return std::atan2(v.y(), v.x());
}

TEST(Animate, HeadMotionGainScalesRollAndTranslation) {
  samples::HeadMotion head;
  head.translation_px = 30;
  head.rotation_deg = 12;
  const Recording r = Record(samples::Expression::kAnger, head);
  const Shape neutral = r.truth.frames[0].shape;
  const HeadMotion h = HeadMotionFromTrack(r.truth, 0);
  AnimateOptions o;
  o.head_motion = 0.5;
  const Animation a = Animate(r.own, neutral, neutral, o, &h);
  for (size_t k = 0; k < a.frames.size(); ++k) {
    const double truth_roll = EyeLineAngle(r.truth.frames[k].shape) - EyeLineAngle(neutral);
    EXPECT_NEAR(EyeLineAngle(a.frames[k].in_image) - EyeLineAngle(neutral), 0.5 * truth_roll, 1e-9);
    // The canonical origin (triangle centroid) moves half as far as in the recording.
    const Eigen::Vector2d c0 = neutral.MeanOf(std::array{35, 44, 32});
    const Eigen::Vector2d truth_shift = r.truth.frames[k].shape.MeanOf(std::array{35, 44, 32}) - c0;
    const Eigen::Vector2d shift = a.frames[k].in_image.MeanOf(std::array{35, 44, 32}) - c0;
    EXPECT_LT((shift - 0.5 * truth_shift).norm(), 1e-6 * neutral.InterOcularDistance()) << k;
  }
}

TEST(Animate, ExtrapolationContinuesPastTheApexAndHoldsTheHead) {
  samples::HeadMotion head;
  head.translation_px = 30;
  head.rotation_deg = 12;
  const Recording r = Record(samples::Expression::kAnger, head);
  const Shape neutral = r.truth.frames[0].shape;
  const HeadMotion h = HeadMotionFromMotion(r.motion);
  AnimateOptions o;
  o.extrapolation = 0.5;
  o.head_motion = 1;
  const Animation a = Animate(r.own, neutral, neutral, o, &h);
  const int apex = r.own.apex_index;
  ASSERT_GE(apex, 2);
  const int extra = static_cast<int>(std::lround(0.5 * apex));
  ASSERT_EQ(static_cast<int>(a.frames.size()), apex + 1 + extra);
  // Up to the apex: the recording itself.
  for (int k = 0; k <= apex; ++k) {
    EXPECT_LT(MaxDistance(a.frames[static_cast<size_t>(k)].in_image,
                          r.truth.frames[static_cast<size_t>(k)].shape),
              1e-6 * neutral.InterOcularDistance());
  }
  // Past it: the onset-to-apex line continued, under the apex's head pose.
  const Shape& d0 = r.own.mean_displacement[0];
  const Shape& da = r.own.mean_displacement[static_cast<size_t>(apex)];
  const Shape last_d = da + (da - d0) * (static_cast<double>(extra) / apex);
  const Affine2d apex_image_from_canonical = landmarks::Inverse(
      r.motion.frames[static_cast<size_t>(apex)].canonical_from_image);
  const Shape expected =
      landmarks::Apply(apex_image_from_canonical, r.motion.neutral_in_canonical + last_d);
  EXPECT_LT(MaxDistance(a.frames.back().in_image, expected), 1e-6 * neutral.InterOcularDistance());
}

TEST(Animate, ExtremeExpressionOnAnExtremeCaricatureIsAdjustedNotBroken) {
  // A mouth exaggerated to twice its width and 2.5 times its height, in surprise at gain 2.5
  // extrapolated past the apex: the raw motion drives the lips into the chin and the nose.
  const Placed face = PlacedFace(5, 50);
  const Shape car = landmarks::Apply(face.image_from_canonical,
                                     StretchPart(face.in_canonical, Part::kMouth, 2.0, 2.5));
  const auto surprise = RampExpression(samples::Expression::kSurprise, 21, 10, face.in_canonical);
  AnimateOptions o;
  o.scaling.gain = 2.5;
  o.extrapolation = 1.0;
  o.adjust = false;
  const Animation raw = Animate(surprise, face.in_image(), car, o);
  o.adjust = true;
  const Animation adjusted = Animate(surprise, face.in_image(), car, o);
  ASSERT_EQ(raw.frames.size(), adjusted.frames.size());
  int broken = 0;
  for (size_t k = 0; k < raw.frames.size(); ++k) {
    const bool violated = !caricature::CheckConstraints(raw.frames[k].in_image).empty();
    broken += violated;
    EXPECT_EQ(adjusted.frames[k].violations_before > 0, violated) << k;
    EXPECT_TRUE(caricature::CheckConstraints(adjusted.frames[k].in_image).empty()) << k;
    EXPECT_EQ(adjusted.frames[k].violations_after, 0) << k;
    if (!violated) {  // a sound frame is left exactly as it was
      EXPECT_EQ(MaxDistance(adjusted.frames[k].in_image, raw.frames[k].in_image), 0.0) << k;
    }
  }
  EXPECT_GE(broken, 5);  // the case does break frames, so the adjustment had work to do
  EXPECT_EQ(adjusted.adjustments.frames_violating_before, broken);
  EXPECT_EQ(adjusted.adjustments.frames_violating_after, 0);
  EXPECT_GT(adjusted.adjustments.max_displacement_iod, 0.0);
  // Adjusted, not flattened: the apex still shows the open mouth (lip top to bottom at least
  // 1.5 times the caricature's closed mouth).
  const auto m = static_cast<size_t>(Part::kMouth);
  const auto open = MeasureParts(adjusted.frames[10].in_canonical)[m].height;
  EXPECT_GT(open, 1.5 * MeasureParts(adjusted.caricature_in_canonical)[m].height);
}

TEST(Animate, AFrameNoAdjustmentCanMakeSoundHasItsMotionBackedOff) {
  // The extreme case above with a solver too weak (one round, two iterations) for the worst
  // frames at their full motion: those are drawn with the motion scaled towards the neutral
  // caricature until the weak adjustment suffices; no frame is left broken.
  const Placed face = PlacedFace(5, 50);
  // The caricature made sound first (as MakeCaricature does), so that its neutral frame is.
  const Shape car = caricature::AdjustOrThrow(landmarks::Apply(
      face.image_from_canonical, StretchPart(face.in_canonical, Part::kMouth, 2.0, 2.5))).shape;
  ASSERT_TRUE(caricature::CheckConstraints(car).empty());
  const auto surprise = RampExpression(samples::Expression::kSurprise, 21, 10, face.in_canonical);
  AnimateOptions o;
  o.scaling.gain = 2.5;
  o.extrapolation = 1.0;
  o.adjust_options.max_rounds = 1;
  o.adjust_options.max_iterations = 2;
  o.adjust_options.initial_penalty = 1.0;
  const Animation a = Animate(surprise, face.in_image(), car, o);
  EXPECT_GE(a.adjustments.frames_backed_off, 1);
  EXPECT_EQ(a.adjustments.frames_violating_after, 0);
  int backed = 0;
  for (size_t k = 0; k < a.frames.size(); ++k) {
    const AnimationFrame& f = a.frames[k];
    EXPECT_TRUE(caricature::CheckConstraints(f.in_image).empty()) << k;
    if (f.motion_scale < 1.0) {
      ++backed;
      EXPECT_GT(f.violations_before, 0) << k;  // only a broken frame is backed off
    }
    if (f.violations_before == 0) {
      EXPECT_EQ(f.motion_scale, 1.0) << k;
    }
  }
  EXPECT_EQ(backed, a.adjustments.frames_backed_off);
}

TEST(Animate, RefusesWhatItCannotDo) {
  const Recording r = Record(samples::Expression::kAnger, {});
  const Shape neutral = r.truth.frames[0].shape;
  AnimateOptions o;
  o.head_motion = 1;
  EXPECT_THROW(Animate(r.own, neutral, neutral, o), Error);  // no head motion given
  HeadMotion h = HeadMotionFromMotion(r.motion);
  h.image_from_neutral_image.pop_back();
  EXPECT_THROW(Animate(r.own, neutral, neutral, o, &h), Error);  // frame counts differ
  o.head_motion = -1;
  EXPECT_THROW(o.Check(), Error);
  o.head_motion = 0;
  o.extrapolation = 11;
  EXPECT_THROW(o.Check(), Error);
  Shape bad = neutral;
  bad[3].x() = std::nan("");
  EXPECT_THROW(Animate(r.own, neutral, bad, {}), Error);
  // A track without stabilising transforms has no head motion to give.
  landmarks::ShapeSequence plain = r.truth;
  for (auto& f : plain.frames) f.stabilized_from_image.reset();
  EXPECT_THROW(HeadMotionFromTrack(plain, 0), Error);
}

TEST(Animate, LostFramesOfTheHeadAreFilledFromTheirNeighbours) {
  samples::HeadMotion head;
  head.translation_px = 30;
  head.rotation_deg = 12;
  const Recording r = Record(samples::Expression::kAnger, head);
  const Shape neutral = r.truth.frames[0].shape;
  HeadMotion h = HeadMotionFromTrack(r.truth, 0);
  h.image_from_neutral_image[20].reset();
  AnimateOptions o;
  o.head_motion = 1;
  const Animation a = Animate(r.own, neutral, neutral, o, &h);
  // Frame 20's pose is the mean of 19's and 21's: close to the truth of a smooth head motion.
  EXPECT_LT(MaxDistance(a.frames[20].in_image, r.truth.frames[20].shape), 0.02 * neutral.InterOcularDistance());
  EXPECT_LT(MaxDistance(a.frames[21].in_image, r.truth.frames[21].shape), 1e-6 * neutral.InterOcularDistance());
}

}  // namespace
}  // namespace expcap::animation
