#include "expcap/landmarks/shape.h"

#include <cmath>
#include <limits>

#include <Eigen/LU>  // Matrix2d::inverse()

namespace expcap::landmarks {

Shape::Shape() {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  points.fill(Eigen::Vector2d(nan, nan));
}

Shape Shape::Zero() {
  Shape s;
  s.points.fill(Eigen::Vector2d::Zero());
  return s;
}

bool Shape::AllFinite() const {
  for (const auto& p : points) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return false;
  }
  return true;
}

double Shape::InterOcularDistance() const {
  return ((*this)[kInterOcularA] - (*this)[kInterOcularB]).norm();
}

Eigen::Vector2d Shape::Centroid() const {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const auto& p : points) sum += p;
  return sum / kNumPoints;
}

Eigen::Vector2d Shape::MeanOf(std::span<const int> indices) const {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int i : indices) sum += (*this)[i];
  return indices.empty() ? sum : Eigen::Vector2d(sum / static_cast<double>(indices.size()));
}

std::array<Eigen::Vector2d, kNumArrangementPoints> Shape::ArrangementPoints() const {
  std::array<Eigen::Vector2d, kNumArrangementPoints> out;
  for (int k = 0; k < kNumArrangementPoints; ++k) {
    out[static_cast<size_t>(k)] = MeanOf(ArrangementGroup(static_cast<ArrangementPoint>(k)));
  }
  return out;
}

Eigen::Matrix<double, 2, kNumPoints> Shape::AsMatrix() const {
  Eigen::Matrix<double, 2, kNumPoints> m;
  for (int i = 0; i < kNumPoints; ++i) m.col(i) = (*this)[i];
  return m;
}

Shape Shape::FromMatrix(const Eigen::Matrix<double, 2, kNumPoints>& m) {
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = m.col(i);
  return s;
}

Shape Shape::operator+(const Shape& other) const {
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = (*this)[i] + other[i];
  return s;
}

Shape Shape::operator-(const Shape& other) const {
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = (*this)[i] - other[i];
  return s;
}

Shape Shape::operator*(double k) const {
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = (*this)[i] * k;
  return s;
}

double NormalizedMeanError(const Shape& shape, const Shape& reference) {
  double sum = 0.0;
  for (int i = 0; i < kNumPoints; ++i) sum += (shape[i] - reference[i]).norm();
  return sum / kNumPoints / reference.InterOcularDistance();
}

Eigen::Vector2d Apply(const Affine2d& t, const Eigen::Vector2d& x) {
  return t.leftCols<2>() * x + t.col(2);
}

Shape Apply(const Affine2d& t, const Shape& s) {
  Shape out;
  for (int i = 0; i < kNumPoints; ++i) out[i] = Apply(t, s[i]);
  return out;
}

Affine2d Inverse(const Affine2d& t) {
  Affine2d inv;
  const Eigen::Matrix2d a_inv = t.leftCols<2>().inverse();
  inv.leftCols<2>() = a_inv;
  inv.col(2) = -a_inv * t.col(2);
  return inv;
}

Affine2d Compose(const Affine2d& outer, const Affine2d& inner) {
  Affine2d out;
  out.leftCols<2>() = outer.leftCols<2>() * inner.leftCols<2>();
  out.col(2) = outer.leftCols<2>() * inner.col(2) + outer.col(2);
  return out;
}

Affine2d IdentityAffine() {
  Affine2d t = Affine2d::Zero();
  t(0, 0) = 1.0;
  t(1, 1) = 1.0;
  return t;
}

}  // namespace expcap::landmarks
