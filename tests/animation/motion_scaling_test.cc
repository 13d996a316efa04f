// The part-size rule of motion scaling (paper 6.3: motion exaggerated with the shape).
#include "expcap/animation/motion_scaling.h"

#include <cmath>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "test_faces.h"

namespace expcap::animation {
namespace {

using landmarks::Part;
using landmarks::Shape;
using testing::CanonicalFace;
using testing::StretchPart;

TEST(MeasureParts, PositiveOnGeneratedFacesAndScaleWithTheFace) {
  for (int id = 0; id < 8; ++id) {
    const Shape face = CanonicalFace(id, 100 + static_cast<uint64_t>(id));
    const PartSizes sizes = MeasureParts(face);
    // Twice as large and turned: every length doubles.
    landmarks::Affine2d t;
    const double a = 0.4;
    t << 2 * std::cos(a), -2 * std::sin(a), 5, 2 * std::sin(a), 2 * std::cos(a), -3;
    const PartSizes twice = MeasureParts(landmarks::Apply(t, face));
    for (Part p : landmarks::kAllParts) {
      const auto i = static_cast<size_t>(p);
      // Every part at least 2 % of the inter-ocular distance in both directions.
      EXPECT_GT(sizes[i].width, 0.02 * face.InterOcularDistance()) << landmarks::PartName(p);
      EXPECT_GT(sizes[i].height, 0.02 * face.InterOcularDistance()) << landmarks::PartName(p);
      EXPECT_NEAR(twice[i].width, 2 * sizes[i].width, 1e-12);
      EXPECT_NEAR(twice[i].height, 2 * sizes[i].height, 1e-12);
    }
  }
}

TEST(MeasureParts, RefusesNonFinitePoints) {
  Shape face = CanonicalFace(1, 11);
  face[landmarks::kMouthCornerLeft].x() = std::nan("");
  EXPECT_THROW(MeasureParts(face), Error);
}

TEST(PartScales, StretchedMouthScalesOnlyTheMouth) {
  const Shape face = CanonicalFace(2, 22);
  const Shape wide = StretchPart(face, Part::kMouth, 1.4, 0.8);
  MotionScalingOptions o;
  o.gain = 1.5;
  const PartScales s = ComputePartScales(face, wide, o);
  // Mouth corners are nearly level and the lip top/bottom nearly vertical in the canonical
  // frame, so the measured ratios are close to the stretch itself.
  EXPECT_NEAR(s.of(Part::kMouth).x() / 1.5, 1.4, 0.01);
  EXPECT_NEAR(s.of(Part::kMouth).y() / 1.5, 0.8, 0.01);
  for (Part p : landmarks::kAllParts) {
    if (p == Part::kMouth) continue;
    EXPECT_NEAR(s.of(p).x(), 1.5, 1e-12) << landmarks::PartName(p);
    EXPECT_NEAR(s.of(p).y(), 1.5, 1e-12) << landmarks::PartName(p);
  }
  // The displacement of each point is multiplied by its own part's factors.
  const Shape d = samples::MeanExpressionDisplacement(samples::Expression::kHappiness);
  const Shape scaled = ScaleDisplacement(d, s);
  for (const auto& info : landmarks::Points()) {
    const Eigen::Vector2d f = s.of(info.part);
    EXPECT_NEAR(scaled[info.index].x(), f.x() * d[info.index].x(), 1e-15);
    EXPECT_NEAR(scaled[info.index].y(), f.y() * d[info.index].y(), 1e-15);
  }
}

TEST(PartScales, SmallEyeAndRaisedBrowGap) {
  const Shape face = CanonicalFace(3, 33);
  // A small exaggerated eye (paper 6.3's "small exaggerated eye blinks smaller"): its lids close
  // in by 0.6 about the eye centre; the brow-to-eye gap is the same, so the brow is unchanged.
  const Shape small_eye = StretchPart(face, Part::kEyeLeft, 1.0, 0.6);
  const PartScales s = ComputePartScales(face, small_eye, {});
  EXPECT_NEAR(s.of(Part::kEyeLeft).y(), 0.6, 0.02);
  EXPECT_NEAR(s.of(Part::kEyeLeft).x(), 1.0, 0.02);
  EXPECT_NEAR(s.of(Part::kBrowLeft).y(), 1.0, 1e-12);
  EXPECT_NEAR(s.of(Part::kEyeRight).y(), 1.0, 1e-12);
}

TEST(PartScales, UniformRuleIsTheGainEverywhere) {
  const Shape face = CanonicalFace(4, 44);
  MotionScalingOptions o;
  o.rule = MotionRule::kUniform;
  o.gain = 0.7;
  const PartScales s = ComputePartScales(face, StretchPart(face, Part::kMouth, 2, 2), o);
  for (Part p : landmarks::kAllParts) EXPECT_EQ(s.of(p), Eigen::Vector2d(0.7, 0.7));
}

TEST(PartScales, RatiosAreClamped) {
  const Shape face = CanonicalFace(5, 55);
  MotionScalingOptions o;
  o.max_ratio = 3;
  const PartScales s = ComputePartScales(face, StretchPart(face, Part::kMouth, 10, 0.05), o);
  EXPECT_DOUBLE_EQ(s.of(Part::kMouth).x(), 3.0);
  EXPECT_DOUBLE_EQ(s.of(Part::kMouth).y(), 1.0 / 3.0);
}

TEST(PartScales, RefusesADegenerateReferenceAndBadOptions) {
  const Shape face = CanonicalFace(6, 66);
  EXPECT_THROW(ComputePartScales(StretchPart(face, Part::kMouth, 0, 0), face, {}), Error);
  MotionScalingOptions o;
  o.gain = -1;
  EXPECT_THROW(o.Check(), Error);
  o.gain = 1;
  o.max_ratio = 0.5;
  EXPECT_THROW(o.Check(), Error);
  o.max_ratio = std::nan("");
  EXPECT_THROW(o.Check(), Error);
}

TEST(MotionRule, NamesRoundTrip) {
  for (MotionRule r : {MotionRule::kUniform, MotionRule::kPartSize}) {
    EXPECT_EQ(MotionRuleFromName(MotionRuleName(r)), r);
  }
  EXPECT_FALSE(MotionRuleFromName("sideways").has_value());
}

}  // namespace
}  // namespace expcap::animation
