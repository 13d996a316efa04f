// The contour check's IOD-relative tolerance (FindContourCrossings(shape, tolerance_iod)): on the
// generator's mean face at a small size (IOD 50 px), a cupid's-bow kink a fraction of a pixel deep
// is a crossing for the exact check but not with the tracker's tolerance, while real folds (an
// eye turned inside out, the mouth contour scrambled) are found with and without it; the
// verdicts do not change under similarity transforms (IOD units scale with the face).
#include "expcap/landmarks/shape_checks.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "expcap/samples/synthetic.h"

namespace expcap::landmarks {
namespace {

constexpr double kTrackerTolerance = 0.02;  // TrackVideoOptions::contour_tolerance_iod

// The mean neutral face scaled to `iod` px (outer eye corners), centred at (200, 150).
Shape SmallFace(double iod) {
  Shape s = samples::MeanNeutralShape();
  const double k = iod / s.InterOcularDistance();
  const Eigen::Vector2d c = s[kOuterEyeCornerLeft];
  for (auto& p : s.points) p = Eigen::Vector2d(200, 150) + k * (p - c);
  return s;
}

// Point 50 (top centre of the upper lip) put `depth` px across the middle of the segment 48-49
// (on the side away from 51): the segment 50-51 then crosses 48-49 that shallowly.
Shape CupidsBowKink(Shape s, double depth) {
  const Eigen::Vector2d a = s[48], b = s[49];
  const Eigen::Vector2d along = a + 0.5 * (b - a);
  Eigen::Vector2d n(-(b - a).y(), (b - a).x());
  n.normalize();
  if ((s[51] - along).dot(n) > 0) n = -n;  // away from 51
  s[50] = along + depth * n;
  return s;
}

// The left eye folded: an upper lid point and the lower lid point below it swapped (the two lid
// contours cross in the middle of the eye).
Shape FoldedEye(Shape s) {
  std::swap(s[36], s[40]);
  return s;
}

// Two points of the outer mouth contour swapped (as a block sliding onto the other lip does).
Shape ScrambledMouth(Shape s) {
  std::swap(s[49], s[55]);
  return s;
}

Shape Transformed(const Shape& s, double angle, double scale, const Eigen::Vector2d& t, bool mirror) {
  Shape out = s;
  const double c = std::cos(angle), si = std::sin(angle);
  for (auto& p : out.points) {
    const Eigen::Vector2d q(mirror ? -p.x() : p.x(), p.y());
    p = scale * Eigen::Vector2d(c * q.x() - si * q.y(), si * q.x() + c * q.y()) + t;
  }
  return out;
}

TEST(ShapeChecksTolerance, SoundSmallFaceHasNone) {
  for (double iod : {30.0, 50.0, 100.0}) {
    EXPECT_TRUE(FindContourCrossings(SmallFace(iod)).empty()) << iod;
    EXPECT_TRUE(FindContourCrossings(SmallFace(iod), kTrackerTolerance).empty()) << iod;
  }
}

TEST(ShapeChecksTolerance, SubPixelKinkIsNotAFold) {
  const Shape s = CupidsBowKink(SmallFace(50), 0.25);
  const auto exact = FindContourCrossings(s);
  ASSERT_FALSE(exact.empty()) << "the construction must cross";
  for (const auto& c : exact) {
    EXPECT_LE(CrossingDepth(s[c.a0], s[c.a1], s[c.b0], s[c.b1]), 0.25 + 1e-9);
  }
  EXPECT_TRUE(FindContourCrossings(s, kTrackerTolerance).empty());
  EXPECT_TRUE(FindSelfCrossings(s, Part::kMouth, kTrackerTolerance).empty());
}

TEST(ShapeChecksTolerance, RealFoldsAreFound) {
  for (double iod : {30.0, 50.0, 100.0}) {
    const Shape eye = FoldedEye(SmallFace(iod));
    EXPECT_FALSE(FindContourCrossings(eye).empty()) << iod;
    EXPECT_FALSE(FindSelfCrossings(eye, Part::kEyeLeft, kTrackerTolerance).empty()) << iod;
    const Shape mouth = ScrambledMouth(SmallFace(iod));
    EXPECT_FALSE(FindContourCrossings(mouth).empty()) << iod;
    EXPECT_FALSE(FindSelfCrossings(mouth, Part::kMouth, kTrackerTolerance).empty()) << iod;
    // The folds are deep: some crossing more than 0.05 IOD from every end point.
    for (const Shape& s : {eye, mouth}) {
      double deepest = 0.0;
      for (const auto& c : FindContourCrossings(s)) {
        deepest = std::max(deepest, CrossingDepth(s[c.a0], s[c.a1], s[c.b0], s[c.b1]));
      }
      EXPECT_GT(deepest, 0.05 * iod) << iod;
    }
  }
}

TEST(ShapeChecksTolerance, VerdictsAreSimilarityInvariant) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-3.1, 3.1), scale(0.3, 6.0), shift(-500, 500);
  const Shape base = SmallFace(50);
  const std::vector<std::pair<Shape, bool>> cases = {{base, false},
                                                     {CupidsBowKink(base, 0.25), false},
                                                     {FoldedEye(base), true},
                                                     {ScrambledMouth(base), true}};
  for (int k = 0; k < 50; ++k) {
    const double a = angle(rng), sc = scale(rng);
    const Eigen::Vector2d t(shift(rng), shift(rng));
    for (size_t i = 0; i < cases.size(); ++i) {
      const Shape s = Transformed(cases[i].first, a, sc, t, k % 2 == 1);
      EXPECT_EQ(!FindContourCrossings(s, kTrackerTolerance).empty(), cases[i].second)
          << "case " << i << " trial " << k;
    }
  }
}

TEST(ShapeChecksTolerance, DepthOfSimpleCrossings) {
  // Two diagonals of a 2 x 2 square: each end point is sqrt 2 from the other diagonal; a T (an
  // end point on the other segment): 0; an end point 0.1 across: 0.1.
  const Eigen::Vector2d a0(0, 0), a1(2, 2), b0(0, 2), b1(2, 0);
  EXPECT_NEAR(CrossingDepth(a0, a1, b0, b1), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(CrossingDepth({0, 0}, {2, 0}, {1, 0}, {1, 3}), 0.0, 1e-12);
  EXPECT_NEAR(CrossingDepth({0, 0}, {4, 0}, {1, -0.1}, {1, 3}), 0.1, 1e-12);
}

}  // namespace
}  // namespace expcap::landmarks
