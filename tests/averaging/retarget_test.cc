// Retargeting (6.2 step 3, 6.3): an expression put onto a face in image coordinates.
#include "expcap/averaging/retarget.h"

#include <cmath>

#include <gtest/gtest.h>

#include "expcap/averaging/average.h"
#include "expcap/base/error.h"
#include "expcap/normalize/canonical.h"
#include "expcap/samples/synthetic.h"

namespace expcap::averaging {
namespace {

using landmarks::Shape;

double MaxDistance(const Shape& a, const Shape& b) {
  double d = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

struct Recorded {
  landmarks::ShapeSequence truth;
  Expression personal;
};

// A person's anger on a still head (anger leaves the triangle points in place, so every frame's
// canonical frame is the neutral's), kept as their personal expression frame for frame.
Recorded RecordAnger() {
  const samples::Person person = samples::MakePerson(5, 55);
  samples::ClipOptions o;
  o.expression = samples::Expression::kAnger;
  o.frames = 50;
  const samples::ClipGenerator clip(person, o);
  Recorded r;
  r.truth = clip.TruthSequence();
  ExpressionSample s;
  s.motion = normalize::ComputeMotion(r.truth, {});
  s.segment = normalize::SegmentFromRange(s.motion, 0, 49);
  AverageOptions ao;
  ao.alignment = TimeAlignment::kNone;
  r.personal = PersonalExpression(s, "anger", ao);
  return r;
}

TEST(Retarget, OwnExpressionOnOwnFaceGivesTheRecording) {
  const Recorded r = RecordAnger();
  const auto out = Retarget(r.personal, r.truth.frames[0].shape, {});
  ASSERT_EQ(out.frames.size(), 50u);
  EXPECT_EQ(out.meta.coordinate_frame, "image");
  for (size_t k = 0; k < 50; ++k) {
    EXPECT_TRUE(out.frames[k].success);
    EXPECT_LT(MaxDistance(out.frames[k].shape, r.truth.frames[k].shape), 1e-9) << k;
    EXPECT_NEAR(out.frames[k].timestamp_s, static_cast<double>(k) / 25.0, 1e-12);
  }
}

TEST(Retarget, FollowsTheTargetFacesPoseAndSize) {
  const Recorded r = RecordAnger();
  const Shape face = samples::MakePerson(9, 99, 80.0).neutral_in_face;
  const auto base = Retarget(r.personal, face, {});
  // The same face turned by 30 degrees, twice as large, elsewhere in the image.
  const double a = 30.0 * 3.14159265358979 / 180.0;
  landmarks::Affine2d s;
  s << 2 * std::cos(a), -2 * std::sin(a), 320, 2 * std::sin(a), 2 * std::cos(a), 240;
  const auto moved = Retarget(r.personal, landmarks::Apply(s, face), {});
  for (size_t k = 0; k < base.frames.size(); ++k) {
    EXPECT_LT(MaxDistance(moved.frames[k].shape, landmarks::Apply(s, base.frames[k].shape)), 1e-9);
  }
  // Displacements scale with the target's triangle: image displacement = canonical / scale.
  const double scale = std::sqrt(normalize::kCanonicalTriangleArea / normalize::TriangleArea(face));
  const int apex = r.personal.apex_index;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    EXPECT_NEAR((base.frames[static_cast<size_t>(apex)].shape[i] - face[i]).norm(),
                r.personal.mean_displacement[static_cast<size_t>(apex)][i].norm() / scale, 1e-9);
  }
}

TEST(Retarget, GainResamplingAndExtrapolation) {
  const Recorded r = RecordAnger();
  const Shape face = r.truth.frames[0].shape;
  RetargetOptions o;
  const auto one = Retarget(r.personal, face, o);
  o.gain = 1.5;
  const auto more = Retarget(r.personal, face, o);
  for (size_t k = 0; k < one.frames.size(); ++k) {
    EXPECT_LT(MaxDistance(more.frames[k].shape - face, (one.frames[k].shape - face) * 1.5), 1e-9);
  }
  o = {};
  o.num_frames = 21;
  const auto resampled = Retarget(r.personal, face, o);
  ASSERT_EQ(resampled.frames.size(), 21u);
  EXPECT_LT(MaxDistance(resampled.frames[0].shape, one.frames[0].shape), 1e-9);
  EXPECT_LT(MaxDistance(resampled.frames[20].shape, one.frames[49].shape), 1e-9);
  // The duration is kept: 49 frame steps at 25 fps = 20 steps at 25 * 20 / 49 fps.
  EXPECT_NEAR(resampled.frames[20].timestamp_s, one.frames[49].timestamp_s, 1e-9);

  o = {};
  o.extrapolation = 0.5;
  const std::vector<Shape> d = RetargetDisplacements(r.personal, o);
  const int apex = r.personal.apex_index;
  ASSERT_GE(apex, 2);
  ASSERT_EQ(static_cast<int>(d.size()), apex + 1 + static_cast<int>(std::lround(0.5 * apex)));
  const Shape& d0 = r.personal.mean_displacement[0];
  const Shape& da = r.personal.mean_displacement[static_cast<size_t>(apex)];
  const Shape expected_last = d0 + (da - d0) * (1.0 + std::lround(0.5 * apex) / double(apex));
  EXPECT_LT(MaxDistance(d.back(), expected_last), 1e-12);
  // Beyond the apex, the motion keeps growing along the line.
  EXPECT_GT((d.back() - d0)[landmarks::kMouthCornerLeft].norm() + (d.back() - d0)[17].norm(),
            (da - d0)[landmarks::kMouthCornerLeft].norm() + (da - d0)[17].norm());
}

TEST(Retarget, BadInputIsAnError) {
  const Recorded r = RecordAnger();
  Shape face = r.truth.frames[0].shape;
  RetargetOptions o;
  o.gain = -1;
  EXPECT_THROW(Retarget(r.personal, face, o), Error);
  o = {};
  o.num_frames = 1;
  EXPECT_THROW(Retarget(r.personal, face, o), Error);
  o = {};
  face[3].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Retarget(r.personal, face, o), Error);
  Expression empty = r.personal;
  empty.mean_displacement.clear();
  empty.stddev_displacement.clear();
  EXPECT_THROW(Retarget(empty, r.truth.frames[0].shape, o), Error);
}

}  // namespace
}  // namespace expcap::averaging
