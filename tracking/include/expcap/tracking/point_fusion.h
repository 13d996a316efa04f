// Fusion of the two noisy measurements of the 59 points (issue 7, "fusion, not snapping"): the
// block tracker's frame-to-frame motion (paper 6.1 step 3: precise over a few frames, but it
// accumulates drift) and an independent fit of the frame (dlib's shape predictor: no drift, but
// 1-2 % IOD of frame-to-frame noise of its own). Per point, a scalar constant-position Kalman
// filter on the image position (isotropic, both coordinates share the variance):
//   predict: x = the block tracker's position (previous fused position + this frame's matched
//            motion), P += q, q = (motion_noise * IOD)^2 / max(confidence, floor)^2 (a poorly
//            matched block moves less reliably);
//   update (a frame with a fit): K = P / (P + R), x += K (fit - x), P = (1 - K) P,
//            R = (fit_noise[part] * IOD)^2.
// Between fits the track follows the blocks, and each fit corrects the accumulated drift by the
// share its variance deserves: dlib's noise is averaged away over the frames, its absence of
// drift is kept. Units: image pixels; IOD is the current shape's outer-eye-corner distance.
#pragma once

#include <array>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::tracking {

struct PointFusionOptions {
  // Standard deviation of one frame's block-matched motion of a well matched point (confidence 1),
  // in IOD units. Measured on the annotated dev slice and the real clips (bench/README.md):
  // block matching alone drifts by ~0.4 % IOD per frame on real skin.
  double motion_noise_iod = 0.004;
  // Confidence floor in q (so a failed match does not make the variance infinite).
  double min_confidence = 0.2;
  // Standard deviation of the fit per part (IOD units): the cascade's frame-to-frame noise,
  // larger on the jaw contour (no texture along it) than on the eye corners. Measured with the
  // sub-pixel fits of shape_cascade.h (annotated dev slice, bench/README.md): 0.004 / 0.006
  // 1.175 % mean, 0.008 / 0.01 1.205 %, 0.012 / 0.02 (right for dlib's whole-pixel points)
  // 1.261 %; jitter on still stretches fell with it (0.24 -> 0.21 % IOD; cap12 0.31 -> 0.25).
  double fit_noise_iod = 0.004;
  double fit_noise_jaw_iod = 0.006;
  // Variance of a point right after Reset (IOD units, as a standard deviation).
  double initial_sigma_iod = 0.01;
  // Block matching fails in bursts, not like Gaussian noise (a blink, a fast turn: a block
  // slides by 10-20 px in one frame, annotated slice frame 227). An innovation farther than
  // `gate` standard deviations (of P + R) from the prediction declares the prediction wrong:
  // its variance is raised to the innovation's, so the fit takes over.
  // Only a point whose block matched below gate_confidence (NCC) can be declared wrong so: a
  // well matched block that disagrees with the fit is the fit's error (dlib's jaw on a generated
  // "surprise" face is 5-7 % IOD off, tests/tracking/track_synthetic_test.cc).
  double gate = 3.0;
  double gate_confidence = 0.8;
  // The motion noise is learned per point from the innovations (a jaw block slides along the
  // contour, an eye corner does not): q_i is the running mean (weight `adapt_rate` per fit) of
  // (|innovation|^2 / 2 - R - P_after_last_fit) / frames since, floored at motion_noise_iod^2.
  double adapt_rate = 0.1;
  // Innovations are shrunk by this length (IOD units) before they are used: the fit's error
  // that varies with the expression (dlib's jaw on a generated "surprise" face, 5-7 % IOD) stays
  // out of a track whose blocks match well. 0 for --init auto (the track is in dlib's own
  // convention); TrackVideo uses given_points_dead_zone_iod when the first points are given.
  double dead_zone_iod = 0.0;
  void Check() const;  // throws expcap::Error naming the bad field
};

class PointFusion {
 public:
  explicit PointFusion(const PointFusionOptions& options = {});
  // Starts from known points (first frame, re-acquisition).
  void Reset(const landmarks::Shape& shape_in_image);
  // The block tracker's result for the new frame and its per-point confidences (0..1).
  void Predict(const landmarks::Shape& tracked_in_image,
               const std::array<double, landmarks::kNumPoints>& confidence);
  // A fit of the same frame; non-finite points are skipped. `dead_zone_iod`, when given, is each
  // point's dead zone (IOD units) in place of options().dead_zone_iod.
  void Update(const landmarks::Shape& fit_in_image,
              const std::array<double, landmarks::kNumPoints>* dead_zone_iod = nullptr);
  const landmarks::Shape& shape() const { return shape_; }
  // Standard deviation of point i (pixels).
  double sigma_px(int i) const;
  // Mean standard deviation over the points, IOD units: how uncertain the track has become
  // (a driver refits when it grows beyond what it accepts).
  double mean_sigma_iod() const;

 private:
  double Iod() const;
  PointFusionOptions options_;
  landmarks::Shape shape_;
  std::array<double, landmarks::kNumPoints> variance_{};  // px^2, per coordinate
  std::array<double, landmarks::kNumPoints> q_{};         // learned motion noise, IOD^2 / frame
  std::array<double, landmarks::kNumPoints> weight_since_{};    // sum of 1/c^2 since the last fit
  std::array<double, landmarks::kNumPoints> variance_after_{};  // px^2 right after the last fit
  std::array<double, landmarks::kNumPoints> confidence_{};      // last block confidence
};

}  // namespace expcap::tracking
