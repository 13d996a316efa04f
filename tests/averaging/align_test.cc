// Time alignment: linear resampling, DTW paths and DTW barycentre averaging.
#include "expcap/averaging/align.h"

#include <cmath>

#include <gtest/gtest.h>

#include "expcap/base/error.h"

namespace expcap::averaging {
namespace {

using landmarks::Shape;

// A track whose every point moves as f(u), u in [0, 1] over `frames` frames.
ShapeTrack TrackOf(int frames, double (*f)(double)) {
  ShapeTrack t;
  for (int k = 0; k < frames; ++k) {
    const double u = frames > 1 ? static_cast<double>(k) / (frames - 1) : 0.0;
    Shape s = Shape::Zero();
    for (int i = 0; i < landmarks::kNumPoints; ++i) s[i] = Eigen::Vector2d(f(u), 0.5 * i * f(u));
    t.push_back(s);
  }
  return t;
}

double Bump(double u) { return std::sin(3.14159265358979 * u); }
double Line(double u) { return 2 * u - 1; }

TEST(Align, LinearResamplingIsExactOnLines) {
  const ShapeTrack in = TrackOf(17, Line);
  for (int n : {2, 5, 17, 40}) {
    const ShapeTrack out = ResampleLinear(in, n);
    ASSERT_EQ(out.size(), static_cast<size_t>(n));
    const ShapeTrack expected = TrackOf(n, Line);
    for (int k = 0; k < n; ++k) {
      for (int i = 0; i < landmarks::kNumPoints; ++i) {
        EXPECT_NEAR((out[static_cast<size_t>(k)][i] - expected[static_cast<size_t>(k)][i]).norm(), 0, 1e-12);
      }
    }
  }
  EXPECT_THROW(ResampleLinear(ShapeTrack{}, 5), Error);
}

TEST(Align, DtwPathOfATimeWarpedCopy) {
  // b is a at half speed: every frame of a appears twice.
  const ShapeTrack a = TrackOf(10, Bump);
  ShapeTrack b;
  for (const Shape& s : a) {
    b.push_back(s);
    b.push_back(s);
  }
  const auto path = DtwPath(a, b);
  EXPECT_EQ(path.front(), std::make_pair(0, 0));
  EXPECT_EQ(path.back(), std::make_pair(9, 19));
  for (const auto& [i, j] : path) EXPECT_EQ(i, j / 2) << i << "," << j;
  // Identical tracks align on the diagonal.
  const auto same = DtwPath(a, a);
  ASSERT_EQ(same.size(), a.size());
  for (const auto& [i, j] : same) EXPECT_EQ(i, j);
}

TEST(Align, DbaRecoversACommonShapeUnderWarps) {
  // Three warped versions of the same bump; started from their linear mean (which is blurred),
  // DBA's average comes back to the bump's peak height.
  ShapeTrack base = TrackOf(41, Bump);
  auto warp = [&](double power) {
    ShapeTrack t;
    for (int k = 0; k < 41; ++k) {
      const double u = std::pow(k / 40.0, power);
      t.push_back(ResampleLinear(base, 401)[static_cast<size_t>(std::lround(u * 400))]);
    }
    return t;
  };
  const std::vector<ShapeTrack> tracks = {warp(0.6), warp(1.0), warp(1.6)};
  ShapeTrack initial(41, Shape::Zero());
  for (const auto& t : tracks) {
    for (int k = 0; k < 41; ++k) initial[static_cast<size_t>(k)] = initial[static_cast<size_t>(k)] + t[static_cast<size_t>(k)] * (1.0 / 3);
  }
  auto peak = [](const ShapeTrack& t) {
    double p = 0;
    for (const Shape& s : t) p = std::max(p, s[0].x());
    return p;
  };
  const DbaResult r = DtwBarycenterAverage(tracks, initial, 10, 1.0);
  EXPECT_LT(peak(initial), 0.97);
  EXPECT_GT(peak(r.average), 0.99);
  ASSERT_EQ(r.aligned.size(), 3u);
  for (const auto& t : r.aligned) EXPECT_EQ(t.size(), 41u);
}

}  // namespace
}  // namespace expcap::averaging
