// Shape arithmetic, arrangement points and the Affine2d helpers (property loops over random input).
#include "expcap/landmarks/shape.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace expcap::landmarks {
namespace {

Shape RandomShape(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-500.0, 500.0);
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = {u(rng), u(rng)};
  return s;
}

Affine2d RandomInvertibleAffine(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), scale(0.2, 5.0), shift(-300, 300),
      shear(-0.5, 0.5);
  const double a = angle(rng), s = scale(rng), k = shear(rng);
  Eigen::Matrix2d rot;
  rot << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  Eigen::Matrix2d sh;
  sh << 1.0, k, 0.0, 1.0;
  Affine2d t;
  t.leftCols<2>() = s * rot * sh;
  t.col(2) = Eigen::Vector2d(shift(rng), shift(rng));
  return t;
}

TEST(Shape, DefaultIsNaNAndZeroIsFinite) {
  EXPECT_FALSE(Shape().AllFinite());
  EXPECT_TRUE(Shape::Zero().AllFinite());
  Shape s = Shape::Zero();
  s[17].y() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(s.AllFinite());
}

TEST(Shape, InterOcularDistanceUsesOuterEyeCorners) {
  Shape s = Shape::Zero();
  s[kOuterEyeCornerLeft] = {10, 20};
  s[kOuterEyeCornerRight] = {13, 24};
  EXPECT_DOUBLE_EQ(s.InterOcularDistance(), 5.0);
}

TEST(Shape, MatrixRoundTripAndArithmetic) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 50; ++trial) {
    const Shape a = RandomShape(rng), b = RandomShape(rng);
    const Shape back = Shape::FromMatrix(a.AsMatrix());
    for (int i = 0; i < kNumPoints; ++i) EXPECT_EQ(back[i], a[i]);
    const Shape sum = a + b, diff = sum - b, scaled = a * 2.0;
    for (int i = 0; i < kNumPoints; ++i) {
      EXPECT_NEAR((diff[i] - a[i]).norm(), 0.0, 1e-9);
      EXPECT_EQ(scaled[i], a[i] * 2.0);
    }
    EXPECT_NEAR((a.Centroid() - a.AsMatrix().rowwise().mean()).norm(), 0.0, 1e-9);
  }
}

TEST(Shape, ArrangementPointsAreGroupMeans) {
  std::mt19937 rng(2);
  const Shape s = RandomShape(rng);
  const auto arr = s.ArrangementPoints();
  Eigen::Vector2d mouth = Eigen::Vector2d::Zero();
  for (int i : PartPoints(Part::kMouth)) mouth += s[i];
  mouth /= static_cast<double>(PartPoints(Part::kMouth).size());
  EXPECT_NEAR((arr[static_cast<size_t>(ArrangementPoint::kMouth)] - mouth).norm(), 0.0, 1e-9);
  EXPECT_EQ(arr[static_cast<size_t>(ArrangementPoint::kNoseBottom)], s[kNoseBottom]);
}

TEST(Shape, NormalizedMeanErrorOfAUniformShiftIsShiftOverIod) {
  std::mt19937 rng(3);
  const Shape ref = RandomShape(rng);
  Shape moved = ref;
  for (int i = 0; i < kNumPoints; ++i) moved[i] += Eigen::Vector2d(3.0, 4.0);
  EXPECT_NEAR(NormalizedMeanError(moved, ref), 5.0 / ref.InterOcularDistance(), 1e-12);
  EXPECT_EQ(NormalizedMeanError(ref, ref), 0.0);
}

TEST(Affine2d, InverseAndComposeLaws) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1000, 1000);
  for (int trial = 0; trial < 200; ++trial) {
    const Affine2d a = RandomInvertibleAffine(rng), b = RandomInvertibleAffine(rng);
    const Eigen::Vector2d x(u(rng), u(rng));
    // a after b applied at once equals b then a.
    EXPECT_NEAR((Apply(Compose(a, b), x) - Apply(a, Apply(b, x))).norm(), 0.0,
                1e-9 * (1.0 + x.norm()) * 50);
    // Inverse undoes.
    EXPECT_NEAR((Apply(Inverse(a), Apply(a, x)) - x).norm(), 0.0, 1e-8 * (1.0 + x.norm()));
    const Affine2d id = Compose(a, Inverse(a));
    EXPECT_NEAR((id - IdentityAffine()).norm(), 0.0, 1e-9);
    // Composition is associative.
    const Affine2d c = RandomInvertibleAffine(rng);
    EXPECT_NEAR((Compose(Compose(a, b), c) - Compose(a, Compose(b, c))).norm(), 0.0,
                1e-9 * (1.0 + Compose(Compose(a, b), c).norm()));
  }
  const Eigen::Vector2d x(3, -7);
  EXPECT_EQ(Apply(IdentityAffine(), x), x);
}

TEST(Affine2d, ApplyToShapeMapsEveryPoint) {
  std::mt19937 rng(5);
  const Shape s = RandomShape(rng);
  const Affine2d t = RandomInvertibleAffine(rng);
  const Shape out = Apply(t, s);
  for (int i = 0; i < kNumPoints; ++i) EXPECT_EQ(out[i], Apply(t, s[i]));
}

}  // namespace
}  // namespace expcap::landmarks
