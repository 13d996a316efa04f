// Private: a 2-D thin-plate spline (Bookstein 1989), f(p) = a0 + A p + sum_i w_i U(|p - c_i|),
// U(r) = r^2 log r^2, interpolating (or, with regularization lambda > 0, smoothing) control point
// pairs c_i -> d_i. Reproduces any affine map exactly; bends least (integral of squared second
// derivatives) otherwise.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace expcap::caricature::internal {

class ThinPlateSpline {
 public:
  // Fits the map from `from` to `to` (same count, >= 3 points not all collinear). Throws Error for
  // degenerate control points (the system is singular) or non-finite ones.
  ThinPlateSpline(const std::vector<Eigen::Vector2d>& from, const std::vector<Eigen::Vector2d>& to,
                  double regularization = 0.0);
  Eigen::Vector2d operator()(const Eigen::Vector2d& p) const;

 private:
  std::vector<Eigen::Vector2d> centres_;
  Eigen::Matrix<double, Eigen::Dynamic, 2> w_;  // kernel weights, one row per centre
  Eigen::Matrix<double, 3, 2> a_;               // affine part: [1 x y] * a_
  Eigen::Vector2d shift_;                       // centring and scaling of the inputs, for
  double scale_ = 1.0;                          // conditioning
};

}  // namespace expcap::caricature::internal
