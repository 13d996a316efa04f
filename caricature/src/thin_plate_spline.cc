#include "thin_plate_spline.h"

#include <cmath>
#include <string>

#include <Eigen/LU>

#include "expcap/base/error.h"

namespace expcap::caricature::internal {
namespace {

double Kernel(double r2) { return r2 > 0 ? r2 * std::log(r2) : 0.0; }

}  // namespace

ThinPlateSpline::ThinPlateSpline(const std::vector<Eigen::Vector2d>& from,
                                 const std::vector<Eigen::Vector2d>& to, double regularization) {
  const int n = static_cast<int>(from.size());
  Require(n >= 3 && to.size() == from.size(),
          "thin-plate spline: needs at least 3 control point pairs, got " + std::to_string(n) +
              " and " + std::to_string(to.size()));
  Require(std::isfinite(regularization) && regularization >= 0,
          "thin-plate spline: regularization must be >= 0");
  // Inputs centred and scaled to unit RMS radius, so the kernel's magnitude does not depend on
  // the frame's units (pixels or IOD).
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) {
    Require(from[static_cast<size_t>(i)].allFinite() && to[static_cast<size_t>(i)].allFinite(),
            "thin-plate spline: control point " + std::to_string(i) + " is not finite");
    mean += from[static_cast<size_t>(i)];
  }
  mean /= n;
  double rms = 0;
  for (const auto& p : from) rms += (p - mean).squaredNorm();
  rms = std::sqrt(rms / n);
  Require(rms > 0, "thin-plate spline: all control points coincide");
  shift_ = mean;
  scale_ = 1.0 / rms;
  centres_.reserve(static_cast<size_t>(n));
  for (const auto& p : from) centres_.push_back((p - shift_) * scale_);

  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n + 3, n + 3);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 3, 2);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& ci = centres_[static_cast<size_t>(i)];
    for (int j = 0; j < n; ++j) {
      L(i, j) = Kernel((ci - centres_[static_cast<size_t>(j)]).squaredNorm());
    }
    // Regularisation given relative to the scaled frame (unit RMS radius of the control points).
    L(i, i) += regularization;
    L(i, n) = 1;
    L(i, n + 1) = ci.x();
    L(i, n + 2) = ci.y();
    L(n, i) = 1;
    L(n + 1, i) = ci.x();
    L(n + 2, i) = ci.y();
    rhs.row(i) = to[static_cast<size_t>(i)].transpose();
  }
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(L);
  Require(lu.rank() == n + 3,
          "thin-plate spline: degenerate control points (coincident or all on one line)");
  const Eigen::MatrixXd sol = lu.solve(rhs);
  Require(sol.allFinite() && (L * sol - rhs).norm() <= 1e-6 * (1.0 + rhs.norm()),
          "thin-plate spline: the system could not be solved accurately");
  w_ = sol.topRows(n);
  a_ = sol.bottomRows(3);
}

Eigen::Vector2d ThinPlateSpline::operator()(const Eigen::Vector2d& p_in) const {
  const Eigen::Vector2d p = (p_in - shift_) * scale_;
  Eigen::Vector2d out = a_.row(0).transpose() + p.x() * a_.row(1).transpose() + p.y() * a_.row(2).transpose();
  for (size_t i = 0; i < centres_.size(); ++i) {
    out += Kernel((p - centres_[i]).squaredNorm()) * w_.row(static_cast<Eigen::Index>(i)).transpose();
  }
  return out;
}

}  // namespace expcap::caricature::internal
