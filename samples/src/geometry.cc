#include "geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace expcap::samples::internal {

bool NameHas(int i, std::string_view word) {
  return landmarks::Point(i).name.find(word) != std::string_view::npos;
}

bool InPart(int i, landmarks::Part part) { return landmarks::Point(i).part == part; }

uint64_t MixSeed(uint64_t a, uint64_t b) {
  uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

std::vector<cv::Point2d> CatmullRom(const std::vector<cv::Point2d>& pts, int per_segment,
                                    bool closed) {
  std::vector<cv::Point2d> out;
  const int n = static_cast<int>(pts.size());
  if (n < 2) return pts;
  auto at = [&](int i) {
    if (closed) return pts[static_cast<size_t>(((i % n) + n) % n)];
    return pts[static_cast<size_t>(std::clamp(i, 0, n - 1))];
  };
  const int segments = closed ? n : n - 1;
  for (int s = 0; s < segments; ++s) {
    const cv::Point2d p0 = at(s - 1), p1 = at(s), p2 = at(s + 1), p3 = at(s + 2);
    for (int k = 0; k < per_segment; ++k) {
      const double t = static_cast<double>(k) / per_segment;
      const double t2 = t * t, t3 = t2 * t;
      out.push_back(0.5 * ((2.0 * p1) + (p2 - p0) * t + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2 +
                           (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3));
    }
  }
  if (!closed) out.push_back(pts.back());
  return out;
}

namespace {

// The closed mouth's line between the lips in the neutral face, as y at x: through both corners,
// dipping at the centre to 42 % of the way from the upper lip's top to the lower lip's bottom
// (the upper lip is the thinner one).
double MouthLineY(const landmarks::Shape& neutral, double x) {
  const Eigen::Vector2d cl = neutral[landmarks::kMouthCornerLeft];
  const Eigen::Vector2d cr = neutral[landmarks::kMouthCornerRight];
  const double cx = 0.5 * (cl.x() + cr.x()), hw = 0.5 * (cr.x() - cl.x());
  const double y_corner = 0.5 * (cl.y() + cr.y());
  const double y_centre = neutral[landmarks::kUpperLipTop].y() +
                          0.42 * (neutral[landmarks::kLowerLipBottom].y() -
                                  neutral[landmarks::kUpperLipTop].y());
  const double t = (x - cx) / hw;
  return y_centre + (y_corner - y_centre) * t * t;
}

}  // namespace

InnerLipLayout MakeInnerLipLayout(const landmarks::Shape& neutral) {
  const Eigen::Vector2d cl = neutral[landmarks::kMouthCornerLeft];
  const Eigen::Vector2d cr = neutral[landmarks::kMouthCornerRight];
  const double cx = 0.5 * (cl.x() + cr.x()), hw = 0.5 * (cr.x() - cl.x());
  InnerLipLayout layout;
  std::vector<int> lower_all;
  for (int i : landmarks::PartPoints(landmarks::Part::kMouth)) {
    if (std::abs(neutral[i].x() - cx) >= 0.5 * hw) continue;
    if (NameHas(i, "upper")) layout.upper.push_back(i);
    if (NameHas(i, "lower")) lower_all.push_back(i);
  }
  auto by_x = [&](int a, int b) { return neutral[a].x() < neutral[b].x(); };
  std::sort(layout.upper.begin(), layout.upper.end(), by_x);
  for (int u : layout.upper) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (int l : lower_all) {
      const double d = std::abs(neutral[l].x() - neutral[u].x());
      if (d < best_d) best_d = d, best = l;
    }
    layout.lower.push_back(best);
  }
  return layout;
}

std::vector<Eigen::Vector2d> InnerLipPoints(const InnerLipLayout& layout,
                                            const landmarks::Shape& neutral,
                                            const landmarks::Shape& shape) {
  const size_t n = layout.upper.size();
  std::vector<Eigen::Vector2d> out(2 * n);
  for (size_t j = 0; j < n; ++j) {
    const int u = layout.upper[j], l = layout.lower[j];
    const Eigen::Vector2d nu(neutral[u].x(), MouthLineY(neutral, neutral[u].x()));
    const Eigen::Vector2d nl(neutral[l].x(), MouthLineY(neutral, neutral[l].x()));
    Eigen::Vector2d iu = shape[u] + (nu - neutral[u]);
    Eigen::Vector2d il = shape[l] + (nl - neutral[l]);
    if (il.y() < iu.y()) {  // pressed: meet halfway instead of crossing
      const double mid = 0.5 * (iu.y() + il.y());
      iu.y() = mid;
      il.y() = mid;
    }
    out[j] = iu;
    out[n + j] = il;
  }
  return out;
}

}  // namespace expcap::samples::internal
