#include "expcap/landmarks/shape_checks.h"

#include <algorithm>
#include <cmath>

namespace expcap::landmarks {
namespace {

// Sign of the orientation of (a, b, c): > 0 counter-clockwise (in a y-up frame), 0 collinear.
int Orientation(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  const double v = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
  return (v > 0) - (v < 0);
}

// For collinear a, b, c: whether c lies within the bounding box of [a, b].
bool OnSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return std::min(a.x(), b.x()) <= c.x() && c.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= c.y() && c.y() <= std::max(a.y(), b.y());
}

bool Finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

struct Box {
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  void Add(const Eigen::Vector2d& p) {
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  }
  bool Overlaps(const Box& o) const {
    return x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1;
  }
};

Box PartBox(const Shape& s, Part part) {
  Box b;
  for (int i : PartPoints(part)) {
    if (Finite(s[i])) b.Add(s[i]);
  }
  return b;
}

// Segment k of a part's contour: points (k, k+1), the last one of a closed part wrapping to 0.
int NumSegments(Part part) {
  const int n = static_cast<int>(PartPoints(part).size());
  return PartIsClosed(part) ? n : n - 1;
}

void SegmentEnds(Part part, int k, int* i0, int* i1) {
  const auto pts = PartPoints(part);
  const int n = static_cast<int>(pts.size());
  *i0 = pts[static_cast<size_t>(k)];
  *i1 = pts[static_cast<size_t>((k + 1) % n)];
}

// Minimum depth (shape units) of a counted crossing for a tolerance in IOD units: 0 counts all.
double MinDepth(const Shape& s, double tolerance_iod) {
  if (!(tolerance_iod > 0)) return 0.0;
  const double iod = s.InterOcularDistance();
  return std::isfinite(iod) ? tolerance_iod * iod : 0.0;
}

// Whether segments (a0, a1) and (b0, b1) of `s` cross deeper than min_depth (any crossing when 0).
bool Counts(const Shape& s, int a0, int a1, int b0, int b1, double min_depth) {
  if (!SegmentsCross(s[a0], s[a1], s[b0], s[b1])) return false;
  return min_depth <= 0 || CrossingDepth(s[a0], s[a1], s[b0], s[b1]) > min_depth;
}

}  // namespace

double CrossingDepth(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1,
                     const Eigen::Vector2d& b0, const Eigen::Vector2d& b1) {
  return std::min({DistanceToSegment(a0, b0, b1), DistanceToSegment(a1, b0, b1),
                   DistanceToSegment(b0, a0, a1), DistanceToSegment(b1, a0, a1)});
}

bool SegmentsCross(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                   const Eigen::Vector2d& b1) {
  const int o1 = Orientation(a0, a1, b0), o2 = Orientation(a0, a1, b1);
  const int o3 = Orientation(b0, b1, a0), o4 = Orientation(b0, b1, a1);
  if (o1 * o2 < 0 && o3 * o4 < 0) return true;  // proper crossing
  // An end point on the other segment (touch or collinear overlap).
  return (o1 == 0 && OnSegment(a0, a1, b0)) || (o2 == 0 && OnSegment(a0, a1, b1)) ||
         (o3 == 0 && OnSegment(b0, b1, a0)) || (o4 == 0 && OnSegment(b0, b1, a1));
}

bool PointInPolygon(const Eigen::Vector2d& p, std::span<const Eigen::Vector2d> polygon) {
  bool inside = false;
  const size_t n = polygon.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double len2 = d.squaredNorm();
  if (len2 == 0) return (p - a).norm();
  const double t = std::clamp((p - a).dot(d) / len2, 0.0, 1.0);
  return (p - (a + t * d)).norm();
}

std::vector<ContourCrossing> FindSelfCrossings(const Shape& s, Part part, double tolerance_iod) {
  std::vector<ContourCrossing> out;
  const double min_depth = MinDepth(s, tolerance_iod);
  const int m = NumSegments(part);
  const bool closed = PartIsClosed(part);
  for (int k = 0; k < m; ++k) {
    int a0, a1;
    SegmentEnds(part, k, &a0, &a1);
    if (!Finite(s[a0]) || !Finite(s[a1])) continue;
    for (int l = k + 2; l < m; ++l) {
      if (closed && k == 0 && l == m - 1) continue;  // adjacent through the closing point
      int b0, b1;
      SegmentEnds(part, l, &b0, &b1);
      if (!Finite(s[b0]) || !Finite(s[b1])) continue;
      if (Counts(s, a0, a1, b0, b1, min_depth)) out.push_back({part, a0, a1, part, b0, b1});
    }
  }
  return out;
}

std::vector<ContourCrossing> FindCrossingsBetween(const Shape& s, Part a, Part b,
                                                  double tolerance_iod) {
  std::vector<ContourCrossing> out;
  if (a == b) return out;
  const double min_depth = MinDepth(s, tolerance_iod);
  if (!PartBox(s, a).Overlaps(PartBox(s, b))) return out;
  const int ma = NumSegments(a), mb = NumSegments(b);
  for (int k = 0; k < ma; ++k) {
    int a0, a1;
    SegmentEnds(a, k, &a0, &a1);
    if (!Finite(s[a0]) || !Finite(s[a1])) continue;
    Box sa;
    sa.Add(s[a0]), sa.Add(s[a1]);
    for (int l = 0; l < mb; ++l) {
      int b0, b1;
      SegmentEnds(b, l, &b0, &b1);
      if (!Finite(s[b0]) || !Finite(s[b1])) continue;
      Box sb;
      sb.Add(s[b0]), sb.Add(s[b1]);
      if (!sa.Overlaps(sb)) continue;
      if (Counts(s, a0, a1, b0, b1, min_depth)) out.push_back({a, a0, a1, b, b0, b1});
    }
  }
  return out;
}

std::vector<ContourCrossing> FindContourCrossings(const Shape& s, double tolerance_iod) {
  std::vector<ContourCrossing> out;
  for (int i = 0; i < kNumParts; ++i) {
    const Part a = kAllParts[static_cast<size_t>(i)];
    const auto self = FindSelfCrossings(s, a, tolerance_iod);
    out.insert(out.end(), self.begin(), self.end());
    for (int j = i + 1; j < kNumParts; ++j) {
      const auto between =
          FindCrossingsBetween(s, a, kAllParts[static_cast<size_t>(j)], tolerance_iod);
      out.insert(out.end(), between.begin(), between.end());
    }
  }
  return out;
}

}  // namespace expcap::landmarks
