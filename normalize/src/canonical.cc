#include "expcap/normalize/canonical.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include <ceres/ceres.h>

#include "expcap/base/error.h"
#include "expcap/landmarks/shape_model.h"

namespace expcap::normalize {
namespace {

using landmarks::Affine2d;
using landmarks::Shape;

constexpr std::array<int, 3> kTriangle = {landmarks::kOuterEyeCornerLeft,
                                          landmarks::kOuterEyeCornerRight,
                                          landmarks::kNoseBottom};

bool Finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

void RequireFinitePoints(const Shape& shape, std::span<const int> indices, const char* what) {
  for (int i : indices) {
    Require(Finite(shape[i]), std::string(what) + ": point " + std::to_string(i) + " (" +
                                  std::string(landmarks::Point(i).name) + ") is not finite");
  }
}

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Similarity x -> [a -b; b a] x + t as an Affine2d.
Affine2d SimilarityAffine(double a, double b, double tx, double ty) {
  Affine2d t;
  t << a, -b, tx, b, a, ty;
  return t;
}

// Residual of one point under the similarity parameters (a, b, tx, ty).
struct SimilarityResidual {
  SimilarityResidual(const Eigen::Vector2d& from, const Eigen::Vector2d& to) : from_(from), to_(to) {}
  template <typename T>
  bool operator()(const T* const p, T* residual) const {
    residual[0] = p[0] * from_.x() - p[1] * from_.y() + p[2] - to_.x();
    residual[1] = p[1] * from_.x() + p[0] * from_.y() + p[3] - to_.y();
    return true;
  }
  Eigen::Vector2d from_, to_;
};

}  // namespace

std::string_view MethodName(Method method) {
  switch (method) {
    case Method::kTriangle: return "triangle";
    case Method::kSimilarity: return "similarity";
    case Method::kRobustSimilarity: return "robust-similarity";
    case Method::kAffine: return "affine";
  }
  return "triangle";
}

std::optional<Method> MethodFromName(std::string_view name) {
  for (Method m : {Method::kTriangle, Method::kSimilarity, Method::kRobustSimilarity,
                   Method::kAffine}) {
    if (MethodName(m) == name) return m;
  }
  return std::nullopt;
}

std::vector<int> DefaultStablePoints() {
  // Eye corners barely move with expressions (lids do); the nose is rigid apart from its wings.
  std::vector<int> points = {landmarks::kOuterEyeCornerLeft, landmarks::kInnerEyeCornerLeft,
                             landmarks::kInnerEyeCornerRight, landmarks::kOuterEyeCornerRight};
  for (int i : landmarks::PartPoints(landmarks::Part::kNose)) points.push_back(i);
  return points;
}

void NormalizeOptions::Check() const {
  Require(stable_points.size() >= 2,
          "normalize options: stable_points needs at least 2 points, got " +
              std::to_string(stable_points.size()));
  std::set<int> seen;
  for (int i : stable_points) {
    Require(i >= 0 && i < landmarks::kNumPoints,
            "normalize options: stable point " + std::to_string(i) + " is outside 0..58");
    Require(seen.insert(i).second,
            "normalize options: stable point " + std::to_string(i) + " is listed twice");
  }
  Require(std::isfinite(huber_scale) && huber_scale > 0,
          "normalize options: huber_scale must be > 0, got " + std::to_string(huber_scale));
  Require(max_iterations >= 1,
          "normalize options: max_iterations must be >= 1, got " + std::to_string(max_iterations));
}

double TriangleArea(const Shape& shape) {
  const Eigen::Vector2d& a = shape[landmarks::kOuterEyeCornerLeft];
  const Eigen::Vector2d& b = shape[landmarks::kOuterEyeCornerRight];
  const Eigen::Vector2d& c = shape[landmarks::kNoseBottom];
  return 0.5 * Cross(b - a, c - a);
}

Affine2d TriangleCanonicalFromImage(const Shape& shape_in_image) {
  RequireFinitePoints(shape_in_image, kTriangle, "normalisation triangle");
  const Eigen::Vector2d& a = shape_in_image[landmarks::kOuterEyeCornerLeft];
  const Eigen::Vector2d& b = shape_in_image[landmarks::kOuterEyeCornerRight];
  const Eigen::Vector2d& c = shape_in_image[landmarks::kNoseBottom];
  const double iod = (b - a).norm();
  Require(iod > 0, "normalisation triangle: the outer eye corners (points 35, 44) coincide");
  const double area = TriangleArea(shape_in_image);
  Require(std::abs(area) > 1e-9 * iod * iod,
          "normalisation triangle: points 35, 44 and 32 are collinear (area " +
              std::to_string(area) + " px^2)");
  Require(area > 0,
          "normalisation triangle: the nose bottom (point 32) lies above the eye line "
          "35->44 (face upside down or points mislabelled)");
  const Eigen::Vector2d u = (b - a) / iod;
  Eigen::Matrix2d rotation;  // maps u to +x; proper rotation
  rotation << u.x(), u.y(), -u.y(), u.x();
  const double scale = std::sqrt(kCanonicalTriangleArea / area);
  const Eigen::Vector2d origin = (a + b + c) / 3.0;
  Affine2d t;
  t.leftCols<2>() = scale * rotation;
  t.col(2) = -scale * rotation * origin;
  return t;
}

Affine2d FitSimilarity(const Shape& from, const Shape& to, std::span<const int> indices) {
  Require(indices.size() >= 2, "similarity fit: needs at least 2 points");
  RequireFinitePoints(from, indices, "similarity fit (frame)");
  RequireFinitePoints(to, indices, "similarity fit (reference)");
  // The chosen points as columns (an index listed twice counts twice), then landmarks' weighted
  // least-squares similarity (Umeyama's closed form in 2-D), the one the shape model uses.
  Eigen::Matrix2Xd from_points(2, static_cast<Eigen::Index>(indices.size()));
  Eigen::Matrix2Xd to_points(2, from_points.cols());
  for (size_t k = 0; k < indices.size(); ++k) {
    from_points.col(static_cast<Eigen::Index>(k)) = from[indices[k]];
    to_points.col(static_cast<Eigen::Index>(k)) = to[indices[k]];
  }
  Affine2d t;
  try {
    t = landmarks::FitSimilarity(from_points, to_points);
  } catch (const Error&) {
    throw Error("similarity fit: all stable points of the frame coincide");
  }
  Require(t(0, 0) != 0.0 || t(1, 0) != 0.0, "similarity fit: degenerate reference points");
  return t;
}

Affine2d FitSimilarityRobust(const Shape& from, const Shape& to, std::span<const int> indices,
                             double huber_scale, int max_iterations) {
  const Affine2d initial = FitSimilarity(from, to, indices);
  double p[4] = {initial(0, 0), initial(1, 0), initial(0, 2), initial(1, 2)};
  ceres::Problem problem;
  for (int i : indices) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SimilarityResidual, 2, 4>(
            new SimilarityResidual(from[i], to[i])),
        new ceres::HuberLoss(huber_scale), p);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  Require(summary.IsSolutionUsable(),
          "robust similarity fit failed: " + summary.message);
  Require(std::isfinite(p[0]) && std::isfinite(p[1]) && (p[0] * p[0] + p[1] * p[1]) > 0,
          "robust similarity fit: degenerate solution");
  return SimilarityAffine(p[0], p[1], p[2], p[3]);
}

Affine2d FitAffineExact(const Shape& from, const Shape& to, const std::array<int, 3>& indices) {
  RequireFinitePoints(from, indices, "affine fit (frame)");
  RequireFinitePoints(to, indices, "affine fit (reference)");
  Eigen::Matrix2d f, g;
  f.col(0) = from[indices[1]] - from[indices[0]];
  f.col(1) = from[indices[2]] - from[indices[0]];
  g.col(0) = to[indices[1]] - to[indices[0]];
  g.col(1) = to[indices[2]] - to[indices[0]];
  const double scale_f = f.col(0).squaredNorm() + f.col(1).squaredNorm();
  const double scale_g = g.col(0).squaredNorm() + g.col(1).squaredNorm();
  Require(scale_f > 0 && std::abs(f.determinant()) > 1e-9 * scale_f,
          "affine fit: the frame's triangle is degenerate");
  Require(scale_g > 0 && std::abs(g.determinant()) > 1e-9 * scale_g,
          "affine fit: the reference triangle is degenerate");
  Affine2d t;
  t.leftCols<2>() = g * f.inverse();
  t.col(2) = to[indices[0]] - t.leftCols<2>() * from[indices[0]];
  return t;
}

Normalizer::Normalizer(const Shape& neutral_in_image, const NormalizeOptions& options)
    : options_(options) {
  options_.Check();
  neutral_canonical_from_image_ = TriangleCanonicalFromImage(neutral_in_image);
  neutral_in_canonical_ = landmarks::Apply(neutral_canonical_from_image_, neutral_in_image);
  if (options_.method == Method::kSimilarity || options_.method == Method::kRobustSimilarity) {
    RequireFinitePoints(neutral_in_image, options_.stable_points, "neutral face");
  }
}

Affine2d Normalizer::CanonicalFromImage(const Shape& shape_in_image) const {
  switch (options_.method) {
    case Method::kTriangle:
      return TriangleCanonicalFromImage(shape_in_image);
    case Method::kSimilarity:
      return FitSimilarity(shape_in_image, neutral_in_canonical_, options_.stable_points);
    case Method::kRobustSimilarity:
      return FitSimilarityRobust(shape_in_image, neutral_in_canonical_, options_.stable_points,
                                 options_.huber_scale, options_.max_iterations);
    case Method::kAffine:
      return FitAffineExact(shape_in_image, neutral_in_canonical_, kTriangle);
  }
  return TriangleCanonicalFromImage(shape_in_image);
}

}  // namespace expcap::normalize
