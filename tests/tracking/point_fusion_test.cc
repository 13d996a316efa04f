// Fusion of block-matched motion and an independent fit (point_fusion.h) on simulated
// measurements with known truth: a drifting motion measurement and a noisy but unbiased fit.
#include "expcap/tracking/point_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "expcap/base/error.h"

namespace expcap::tracking {
namespace {

using landmarks::Shape;

// A face-like shape: the mean face's eye corners 100 px apart, other points spread around.
Shape BaseShape() {
  Shape s;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    s[i] = Eigen::Vector2d(200 + 60 * std::cos(0.37 * i), 200 + 60 * std::sin(0.37 * i));
  }
  s[landmarks::kOuterEyeCornerLeft] = Eigen::Vector2d(150, 180);
  s[landmarks::kOuterEyeCornerRight] = Eigen::Vector2d(250, 180);
  return s;
}

struct Errors {
  double fused = 0, fit = 0, motion = 0;
};

// Truth moves smoothly; the block measurement follows the truth's motion with a random-walk
// error (drift) of sd_motion px per frame; the fit sees the truth with white noise sd_fit px,
// every `every` frames. Mean point error over the frames, px.
Errors Simulate(int every, double sd_motion, double sd_fit) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const Shape base = BaseShape();
  PointFusionOptions o;
  o.motion_noise_iod = sd_motion / 100.0;
  o.fit_noise_iod = o.fit_noise_jaw_iod = sd_fit / 100.0;
  PointFusion fusion(o);
  fusion.Reset(base);
  Shape motion_only = base;
  Shape prev_truth = base;
  std::array<double, landmarks::kNumPoints> confidence;
  confidence.fill(1.0);
  Errors e;
  const int frames = 400;
  for (int k = 1; k <= frames; ++k) {
    Shape truth = base;
    for (auto& p : truth.points) p += Eigen::Vector2d(20 * std::sin(k / 15.0), 10 * std::cos(k / 11.0));
    Shape tracked = fusion.shape();
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      const Eigen::Vector2d step = truth[i] - prev_truth[i] + sd_motion * Eigen::Vector2d(n(rng), n(rng));
      tracked[i] += step;
      motion_only[i] += step;
    }
    fusion.Predict(tracked, confidence);
    Shape fit = truth;
    for (auto& p : fit.points) p += sd_fit * Eigen::Vector2d(n(rng), n(rng));
    if (k % every == 0) fusion.Update(fit);
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      e.fused += (fusion.shape()[i] - truth[i]).norm();
      e.fit += (fit[i] - truth[i]).norm();
      e.motion += (motion_only[i] - truth[i]).norm();
    }
    prev_truth = truth;
  }
  const double n_samples = frames * landmarks::kNumPoints;
  e.fused /= n_samples;
  e.fit /= n_samples;
  e.motion /= n_samples;
  return e;
}

TEST(PointFusion, BeatsBothMeasurementsAlone) {
  // Per-frame fit: fusion averages the fit's noise away (error well below the fit's own) and
  // removes the drift the motion alone accumulates.
  const Errors every1 = Simulate(1, 0.3, 1.5);
  std::printf("every frame: fused %.3f px, fit %.3f px, motion alone %.3f px\n", every1.fused,
              every1.fit, every1.motion);
  EXPECT_LT(every1.fused, 0.6 * every1.fit);
  EXPECT_LT(every1.fused, 0.3 * every1.motion);
  // A fit every 4th frame still beats the per-frame fit.
  const Errors every4 = Simulate(4, 0.3, 1.5);
  std::printf("every 4th frame: fused %.3f px\n", every4.fused);
  EXPECT_LT(every4.fused, 0.8 * every4.fit);
}

TEST(PointFusion, PoorConfidenceTrustsTheFitMore) {
  PointFusion fusion;
  const Shape base = BaseShape();
  std::array<double, landmarks::kNumPoints> good, poor;
  good.fill(1.0);
  poor.fill(0.2);
  Shape fit = base;
  for (auto& p : fit.points) p += Eigen::Vector2d(2.0, 0.0);
  fusion.Reset(base);
  fusion.Predict(base, good);
  fusion.Update(fit);
  const double moved_good = fusion.shape()[0].x() - base[0].x();
  fusion.Reset(base);
  fusion.Predict(base, poor);
  fusion.Update(fit);
  const double moved_poor = fusion.shape()[0].x() - base[0].x();
  EXPECT_GT(moved_good, 0.0);
  EXPECT_GT(moved_poor, moved_good);
  EXPECT_LT(moved_poor, 2.0);
}

// A per-point dead zone (given first points, track_video.h): a point with a zone of 0.03 IOD
// takes only the part of the fit's disagreement beyond it, a point with none takes all of it,
// each by the filter's gain (the same for both: same variances).
TEST(PointFusion, PerPointDeadZoneShrinksOnlyItsPoints) {
  PointFusionOptions o;
  o.dead_zone_iod = 0.05;  // replaced by the per-point zones below
  o.adapt_rate = 0.0;
  PointFusion with_zones(o), without(o);
  const Shape base = BaseShape();  // IOD 100 px
  std::array<double, landmarks::kNumPoints> confidence;
  confidence.fill(1.0);
  for (PointFusion* f : {&with_zones, &without}) {
    f->Reset(base);
    f->Predict(base, confidence);
  }
  Shape fit = base;
  for (auto& p : fit.points) p += Eigen::Vector2d(6.0, 0.0);  // 0.06 IOD off, every point
  std::array<double, landmarks::kNumPoints> zones{};
  zones.fill(0.0);
  const int zoned = 3;
  zones[zoned] = 0.03;
  with_zones.Update(fit, &zones);
  PointFusionOptions no_zone = o;
  no_zone.dead_zone_iod = 0.0;
  PointFusion reference(no_zone);
  reference.Reset(base);
  reference.Predict(base, confidence);
  reference.Update(fit);
  const double gain_step = reference.shape()[zoned].x() - base[zoned].x();  // gain x 6 px
  ASSERT_GT(gain_step, 1.0);
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const double moved = with_zones.shape()[i].x() - base[i].x();
    if (i == zoned) {
      EXPECT_NEAR(moved, gain_step * (6.0 - 3.0) / 6.0, 1e-9) << i;  // only the 3 px beyond the zone
    } else {
      EXPECT_NEAR(moved, reference.shape()[i].x() - base[i].x(), 1e-9) << i;
    }
  }
  // Without per-point zones the options' zone (0.05 IOD) applies to every point.
  without.Update(fit);
  EXPECT_NEAR(without.shape()[zoned].x() - base[zoned].x(), gain_step * (6.0 - 5.0) / 6.0, 1e-9);
}

TEST(PointFusion, RejectsBadOptions) {
  PointFusionOptions o;
  o.fit_noise_iod = 0;
  EXPECT_THROW(PointFusion{o}, Error);
  o = {};
  o.min_confidence = 0;
  EXPECT_THROW(PointFusion{o}, Error);
}

}  // namespace
}  // namespace expcap::tracking
