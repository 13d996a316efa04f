#include "expcap/caricature/constraints.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <tuple>

#include <ceres/ceres.h>
#include <nlohmann/json.hpp>

#include "expcap/base/error.h"
#include "expcap/landmarks/shape_checks.h"

namespace expcap::caricature {

using landmarks::Part;
using landmarks::PartName;
using landmarks::PartPoints;
using landmarks::Shape;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Slack reported for a constraint that does not apply (a vertex outside the other chain's x
// range): far above any margin, so its penalty is zero.
constexpr double kNotApplicable = 1e3;
// Height of the outline's top above the highest point, IOD (kOutsideFace).
constexpr double kOutlineHeadroom = 1.0;
// Surrogate margins (IOD, IOD^2 for the star test): just enough to keep a contour from folding.
constexpr double kMonotoneEps = 1e-3;
constexpr double kStarEps = 1e-4;
// Instances with a slack below this (IOD) take part in the adjustment from the start; others join
// only if an adjustment round violates them.
constexpr double kActiveBand = 0.05;

double Val(double x) { return x; }
template <typename J, int N>
double Val(const ceres::Jet<J, N>& x) {
  return x.a;
}

// ---- Constraint instances: one inequality slack(points) >= 0 in the face frame. ----

enum class Op {
  kBelowChain,  // point v below the chain (y_v - chain_max_y(x_v) >= margin)
  kAboveChain,  // point v above the chain (chain_min_y(x_v) - y_v >= margin)
  kOrderX,      // x_w - x_v >= margin
  kOrderY,      // y_w - y_v >= margin
  kInside,      // v inside the face outline (jaw + vertical sides + top) by margin
  kStar,        // sign * cross(p_0 - c, p_1 - c) >= margin, c = mean of points[centre_from..]
  kCentreX,     // sign * (x_0 - mean x of points[1..]) >= margin (an eye's centre beside the bridge)
};

struct Instance {
  ConstraintKind kind;
  Part part_a, part_b;
  Op op;
  // Parameter points in order: for the chain ops v then the chain; for the orders v, w; for
  // kInside v then the jaw 0..16; for kStar p_k, p_{k+1} then the centre points.
  std::vector<int> points;
  double margin = 0;  // IOD (IOD^2 for kStar)
  double sign = 1;    // kStar orientation
  bool surrogate = false;  // not a reported constraint: a sufficient condition for no crossing
  int centre_from = 2;  // kStar: the centre is the mean of points[centre_from..]
};

template <typename T>
struct P2 {
  T x, y;
};

// Chain's y at x: max (want_max) or min over the segments whose x range holds x; false if none.
template <typename T>
bool ChainY(const T* const* p, int first, int n, const T& x, bool want_max, T* out) {
  bool found = false;
  for (int k = first; k + 1 < first + n; ++k) {
    const T& xa = p[k][0];
    const T& xb = p[k + 1][0];
    const double lo = std::min(Val(xa), Val(xb)), hi = std::max(Val(xa), Val(xb));
    if (Val(x) < lo || Val(x) > hi || hi == lo) continue;
    const T y = p[k][1] + (x - xa) * (p[k + 1][1] - p[k][1]) / (xb - xa);
    if (!found || (want_max ? Val(y) > Val(*out) : Val(y) < Val(*out))) *out = y;
    found = true;
  }
  return found;
}

template <typename T>
T SegmentDistance(const T& px, const T& py, const T& ax, const T& ay, const T& bx, const T& by) {
  const T dx = bx - ax, dy = by - ay;
  const T len2 = dx * dx + dy * dy;
  T t = Val(len2) > 0 ? ((px - ax) * dx + (py - ay) * dy) / len2 : T(0);
  if (Val(t) < 0) t = T(0);
  if (Val(t) > 1) t = T(1);
  const T ex = px - (ax + t * dx), ey = py - (ay + t * dy);
  // The tiny constant keeps the derivative finite for a point exactly on the boundary.
  return sqrt(ex * ex + ey * ey + T(1e-24));
}

// slack(points) - extra; >= 0 means satisfied. `top_y`: the face outline's top (kInside).
template <typename T>
T Slack(const Instance& in, const T* const* p, double extra, double top_y) {
  const double m = in.margin + extra;
  const int n = static_cast<int>(in.points.size());
  switch (in.op) {
    case Op::kBelowChain:
    case Op::kAboveChain: {
      T y = T(0);
      const bool below = in.op == Op::kBelowChain;
      if (!ChainY(p, 1, n - 1, p[0][0], below, &y)) return T(kNotApplicable);
      return (below ? p[0][1] - y : y - p[0][1]) - T(m);
    }
    case Op::kOrderX:
      return p[1][0] - p[0][0] - T(m);
    case Op::kOrderY:
      return p[1][1] - p[0][1] - T(m);
    case Op::kInside: {
      // Polygon: jaw 1..17 (blocks), then (x16, top), (x0, top).
      const T top = T(top_y);
      std::array<P2<T>, landmarks::kNumPoints + 2> poly;
      size_t np = 0;
      for (int k = 1; k < n; ++k) poly[np++] = {p[k][0], p[k][1]};
      poly[np++] = {p[n - 1][0], top};
      poly[np++] = {p[1][0], top};
      const T& px = p[0][0];
      const T& py = p[0][1];
      bool inside = false;
      T dist = T(kInf);
      for (size_t i = 0, j = np - 1; i < np; j = i++) {
        const P2<T>& a = poly[i];
        const P2<T>& b = poly[j];
        if ((Val(a.y) > Val(py)) != (Val(b.y) > Val(py))) {
          const double xc = Val(a.x) + (Val(py) - Val(a.y)) * (Val(b.x) - Val(a.x)) /
                                           (Val(b.y) - Val(a.y));
          if (Val(px) < xc) inside = !inside;
        }
        const T d = SegmentDistance(px, py, a.x, a.y, b.x, b.y);
        if (Val(d) < Val(dist)) dist = d;
      }
      return (inside ? dist : -dist) - T(m);
    }
    case Op::kCentreX: {
      T cx = T(0);
      for (int k = 1; k < n; ++k) cx += p[k][0];
      cx /= T(n - 1);
      return T(in.sign) * (p[0][0] - cx) - T(m);
    }
    case Op::kStar: {
      T cx = T(0), cy = T(0);
      for (int k = in.centre_from; k < n; ++k) cx += p[k][0], cy += p[k][1];
      cx /= T(n - in.centre_from), cy /= T(n - in.centre_from);
      const T ax = p[0][0] - cx, ay = p[0][1] - cy, bx = p[1][0] - cx, by = p[1][1] - cy;
      return T(in.sign) * (ax * by - ay * bx) - T(m);
    }
  }
  return T(kNotApplicable);
}

std::vector<int> Cat(std::vector<int> a, const std::vector<int>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// "Chain A above chain B by m": each vertex of A above B, each vertex of B below A, skipping
// vertices the chains share (the eye corners of the two lids).
void AddChainPair(std::vector<Instance>* out, ConstraintKind kind, Part pa, Part pb,
                  const std::vector<int>& upper, const std::vector<int>& lower, double m,
                  bool surrogate) {
  const std::set<int> shared_upper(upper.begin(), upper.end());
  const std::set<int> shared_lower(lower.begin(), lower.end());
  for (int v : upper) {
    if (shared_lower.count(v)) continue;
    out->push_back({kind, pa, pb, Op::kAboveChain, Cat({v}, lower), m, 1, surrogate});
  }
  for (int v : lower) {
    if (shared_upper.count(v)) continue;
    out->push_back({kind, pa, pb, Op::kBelowChain, Cat({v}, upper), m, 1, surrogate});
  }
}

const std::vector<int> kUpperLidLeft = {35, 36, 37, 38};
const std::vector<int> kLowerLidLeft = {35, 40, 39, 38};
const std::vector<int> kUpperLidRight = {41, 42, 43, 44};
const std::vector<int> kLowerLidRight = {41, 46, 45, 44};
const std::vector<int> kUpperLip = {47, 48, 49, 50, 51, 52, 53};
const std::vector<int> kLowerLip = {47, 58, 57, 56, 55, 54, 53};
const std::vector<int> kNoseBase = {30, 31, 32, 33, 34};
// The jaw below the mouth: the ear ends (0-2, 14-16) rise to eye level, and in a turned face
// they come within the mouth's x range without being under it.
const std::vector<int> kLowerJaw = {3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13};

std::vector<int> PartVector(Part part) {
  const auto pts = PartPoints(part);
  return {pts.begin(), pts.end()};
}

// The reported constraints, with the options' margins.
std::vector<Instance> BuildInstances(const ConstraintOptions& o) {
  std::vector<Instance> v;
  v.reserve(160);
  // 5.1 (a): mouth below the nose.
  AddChainPair(&v, ConstraintKind::kMouthIntoNose, Part::kMouth, Part::kNose,
               PartVector(Part::kNose), kUpperLip, o.mouth_nose_margin, false);
  for (int i : PartPoints(Part::kMouth)) {
    v.push_back({ConstraintKind::kMouthIntoNose, Part::kMouth, Part::kNose, Op::kOrderY,
                 {landmarks::kNoseBottom, i}, o.mouth_nose_margin, 1, false});
  }
  // 5.1 (a): mouth above the chin.
  AddChainPair(&v, ConstraintKind::kMouthIntoChin, Part::kMouth, Part::kJaw, kLowerLip, kLowerJaw,
               o.mouth_chin_margin, false);
  // Brows above their eyes.
  AddChainPair(&v, ConstraintKind::kBrowIntoEye, Part::kBrowLeft, Part::kEyeLeft,
               PartVector(Part::kBrowLeft), kUpperLidLeft, o.brow_eye_margin, false);
  AddChainPair(&v, ConstraintKind::kBrowIntoEye, Part::kBrowRight, Part::kEyeRight,
               PartVector(Part::kBrowRight), kUpperLidRight, o.brow_eye_margin, false);
  // Eyes apart, and each eye's centre beside the nose bridge.
  for (int i : PartPoints(Part::kEyeLeft)) {
    for (int j : PartPoints(Part::kEyeRight)) {
      v.push_back({ConstraintKind::kEyesOverlap, Part::kEyeLeft, Part::kEyeRight, Op::kOrderX,
                   {i, j}, o.eye_gap, 1, false});
    }
  }
  for (int b : {27, 28}) {
    v.push_back({ConstraintKind::kEyeIntoNose, Part::kEyeLeft, Part::kNose, Op::kCentreX,
                 Cat({b}, PartVector(Part::kEyeLeft)), o.eye_nose_margin, 1, false});
    v.push_back({ConstraintKind::kEyeIntoNose, Part::kEyeRight, Part::kNose, Op::kCentreX,
                 Cat({b}, PartVector(Part::kEyeRight)), o.eye_nose_margin, -1, false});
  }
  // The mouth the right way up: the upper lip above the lower. (Not the eyes: squinting and
  // blinking expressions and turned faces bring the lids together, a touch the self-crossing
  // check already judges, and holding the lids apart there moved whole eyes, up to 0.5 IOD on
  // anger at 1x over the 811 LFPW caricatures.)
  AddChainPair(&v, ConstraintKind::kLipsSwapped, Part::kMouth, Part::kMouth, kUpperLip,
               kLowerLip, o.lip_margin, false);
  // Inside the face outline: the mouth (5.1 b), the eyes and the nose.
  const std::vector<int> jaw = PartVector(Part::kJaw);
  for (Part part : {Part::kMouth, Part::kNose, Part::kEyeLeft, Part::kEyeRight}) {
    const bool mouth = part == Part::kMouth;
    for (int i : PartPoints(part)) {
      v.push_back({mouth ? ConstraintKind::kLipsOverJaw : ConstraintKind::kOutsideFace, part,
                   Part::kJaw, Op::kInside, Cat({i}, jaw), mouth ? o.jaw_margin : o.outline_margin,
                   1, false});
    }
  }
  return v;
}

// The instances for `o`, built once per thread and margins (a per-frame caller pays nothing).
const std::vector<Instance>& Instances(const ConstraintOptions& o) {
  struct Cache {
    std::array<double, 8> key;
    std::vector<Instance> instances;
  };
  thread_local std::vector<Cache> cache;
  const std::array<double, 8> key = {o.mouth_nose_margin, o.mouth_chin_margin, o.jaw_margin,
                                     o.brow_eye_margin,   o.eye_gap,           o.eye_nose_margin,
                                     o.outline_margin,    o.lip_margin};
  for (const Cache& c : cache) {
    if (c.key == key) return c.instances;
  }
  if (cache.size() >= 8) cache.erase(cache.begin());
  cache.push_back({key, BuildInstances(o)});
  return cache.back().instances;
}

// Sufficient conditions for a part's contour not to cross itself, used by the adjustment only
// for parts found crossing: closed contours star-shaped around their centroid (positive turn in
// the face frame, as the scheme's order runs), brows x-monotone, the nose bridge y-monotone and
// its base x-monotone, the jaw star-shaped around the nose tip (negative turn).
void AddSurrogates(std::deque<Instance>* v, Part part, ConstraintKind kind) {
  const std::vector<int> pts = PartVector(part);
  const int n = static_cast<int>(pts.size());
  // Closed: the edge (p_k, p_k+1) followed by the part's other points, centre = all of them.
  // Open (jaw): the edge followed by the centre points.
  auto star = [&](const std::vector<int>& centre, double sign, bool closed) {
    const int m = closed ? n : n - 1;
    for (int k = 0; k < m; ++k) {
      std::vector<int> pts_k;
      for (int l = 0; l < (closed ? n : 2); ++l) pts_k.push_back(pts[static_cast<size_t>((k + l) % n)]);
      Instance in{kind, part, part, Op::kStar, closed ? pts_k : Cat(pts_k, centre), kStarEps, sign,
                  true};
      in.centre_from = closed ? 0 : 2;
      v->push_back(in);
    }
  };
  auto order = [&](const std::vector<int>& chain, Op op) {
    for (size_t k = 0; k + 1 < chain.size(); ++k) {
      v->push_back({kind, part, part, op, {chain[k], chain[k + 1]}, kMonotoneEps, 1, true});
    }
  };
  switch (part) {
    case Part::kEyeLeft:
    case Part::kEyeRight:
    case Part::kMouth:
      star(pts, 1.0, true);
      break;
    case Part::kBrowLeft:
    case Part::kBrowRight:
      order(pts, Op::kOrderX);
      break;
    case Part::kNose:
      order({27, 28, 29}, Op::kOrderY);
      order(kNoseBase, Op::kOrderX);
      for (int i : {28, 29}) {  // the bridge and tip above the base (else 29-30 crosses it)
        v->push_back({kind, part, part, Op::kAboveChain, Cat({i}, kNoseBase), kMonotoneEps, 1,
                      true});
      }
      break;
    case Part::kJaw:
      star({29}, -1.0, false);
      break;
  }
}

// Sufficient conditions for two parts' contours not to cross, for the pairs the reported
// constraints do not already keep apart: a brow above the jaw (where their x ranges overlap), the
// eyes beside the nose bridge point by point, the brows side by side.
void AddPairSurrogates(std::deque<Instance>* v, Part a, Part b) {
  if (static_cast<int>(a) > static_cast<int>(b)) std::swap(a, b);  // kAllParts order
  const ConstraintKind kind = ConstraintKind::kPartsCross;
  auto pair_order = [&](const std::vector<int>& left, const std::vector<int>& right) {
    for (int i : left) {
      for (int j : right) v->push_back({kind, a, b, Op::kOrderX, {i, j}, kMonotoneEps, 1, true});
    }
  };
  if (a == Part::kJaw && (b == Part::kBrowLeft || b == Part::kBrowRight)) {
    std::vector<Instance> tmp;
    AddChainPair(&tmp, kind, b, a, PartVector(b), PartVector(Part::kJaw), kMonotoneEps, true);
    v->insert(v->end(), tmp.begin(), tmp.end());
  } else if (a == Part::kNose && b == Part::kEyeLeft) {
    pair_order(PartVector(b), {27, 28});
  } else if (a == Part::kNose && b == Part::kEyeRight) {
    pair_order({27, 28}, PartVector(b));
  } else if (a == Part::kBrowLeft && b == Part::kBrowRight) {
    pair_order(PartVector(a), PartVector(b));
  }
}

using FacePoints = std::array<Eigen::Vector2d, landmarks::kNumPoints>;

FacePoints ToFacePoints(const Shape& s, const FaceFrame& f) {
  FacePoints q;
  for (int i = 0; i < landmarks::kNumPoints; ++i) q[static_cast<size_t>(i)] = f.ToFace(s[i]);
  return q;
}

double TopY(const FacePoints& q) {
  double top = kInf;
  for (const auto& p : q) top = std::min(top, p.y());
  return top - kOutlineHeadroom;
}

double EvalSlack(const Instance& in, const FacePoints& q, double top_y, double extra = 0) {
  const double* ptrs[landmarks::kNumPoints];
  for (size_t k = 0; k < in.points.size(); ++k) {
    ptrs[k] = q[static_cast<size_t>(in.points[k])].data();
  }
  return Slack<double>(in, ptrs, extra, top_y);
}

// Groups violations by (kind, part_a, part_b).
struct Grouper {
  std::map<std::tuple<int, int, int>, Violation> groups;
  void Add(ConstraintKind kind, Part a, Part b, const std::vector<int>& pts, double amount) {
    auto key = std::make_tuple(static_cast<int>(kind), static_cast<int>(a), static_cast<int>(b));
    auto [it, fresh] = groups.try_emplace(key);
    Violation& v = it->second;
    if (fresh) v.kind = kind, v.part_a = a, v.part_b = b;
    v.points.insert(v.points.end(), pts.begin(), pts.end());
    v.amount_iod = std::max(v.amount_iod, amount);
  }
  std::vector<Violation> Take() {
    std::vector<Violation> out;
    for (auto& [key, v] : groups) {
      std::sort(v.points.begin(), v.points.end());
      v.points.erase(std::unique(v.points.begin(), v.points.end()), v.points.end());
      out.push_back(std::move(v));
    }
    return out;
  }
};

double CrossingDepth(const FacePoints& q, const landmarks::ContourCrossing& c) {
  auto at = [&](int i) { return q[static_cast<size_t>(i)]; };
  return std::min({landmarks::DistanceToSegment(at(c.a0), at(c.b0), at(c.b1)),
                   landmarks::DistanceToSegment(at(c.a1), at(c.b0), at(c.b1)),
                   landmarks::DistanceToSegment(at(c.b0), at(c.a0), at(c.a1)),
                   landmarks::DistanceToSegment(at(c.b1), at(c.a0), at(c.a1))});
}

// The check on face-frame points; `crossings` receives the crossings found (for the surrogates).
std::vector<Violation> CheckFace(const Shape& shape_in_face, const FacePoints& q,
                                 const std::vector<Instance>& instances, double top_y,
                                 std::vector<landmarks::ContourCrossing>* crossings) {
  Grouper g;
  for (const Instance& in : instances) {
    const double s = EvalSlack(in, q, top_y);
    if (s < 0) {
      // The points of the constraint that matter: the vertex and, for chains, nothing more
      // (the chain is the other part's boundary); for orders both points.
      std::vector<int> pts = {in.points[0]};
      if (in.op == Op::kOrderX || in.op == Op::kOrderY) pts.push_back(in.points[1]);
      g.Add(in.kind, in.part_a, in.part_b, pts, -s);
    }
  }
  auto found = landmarks::FindContourCrossings(shape_in_face);
  for (const auto& c : found) {
    g.Add(c.self() ? ConstraintKind::kSelfCrossing : ConstraintKind::kPartsCross, c.part_a,
          c.part_b, {c.a0, c.a1, c.b0, c.b1}, CrossingDepth(q, c));
  }
  if (crossings) *crossings = std::move(found);
  return g.Take();
}

Shape ShapeOf(const FacePoints& q) {
  Shape s;
  for (int i = 0; i < landmarks::kNumPoints; ++i) s[i] = q[static_cast<size_t>(i)];
  return s;
}

std::vector<Violation> NonFiniteViolation(const Shape& shape) {
  Violation v;
  v.kind = ConstraintKind::kNonFinite;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    if (!std::isfinite(shape[i].x()) || !std::isfinite(shape[i].y())) v.points.push_back(i);
  }
  if (v.points.empty()) {  // finite but degenerate: the IOD is zero
    v.points = {landmarks::kInterOcularA, landmarks::kInterOcularB};
  }
  v.amount_iod = kInf;
  return {v};
}

bool FrameUsable(const Shape& shape) {
  if (!shape.AllFinite()) return false;
  const double iod = shape.InterOcularDistance();
  return std::isfinite(iod) && iod > 0 &&
         (shape.MeanOf(PartPoints(Part::kEyeRight)) - shape.MeanOf(PartPoints(Part::kEyeLeft)))
                 .norm() > 0;
}

// ---- Ceres terms ----

struct DataTerm {
  Eigen::Vector2d q0;
  template <typename T>
  bool operator()(const T* q, T* r) const {
    r[0] = q[0] - T(q0.x());
    r[1] = q[1] - T(q0.y());
    return true;
  }
};

struct EdgeTerm {
  Eigen::Vector2d d0;  // q0_j - q0_i
  double w;
  template <typename T>
  bool operator()(const T* qi, const T* qj, T* r) const {
    r[0] = T(w) * (qj[0] - qi[0] - T(d0.x()));
    r[1] = T(w) * (qj[1] - qi[1] - T(d0.y()));
    return true;
  }
};

struct PenaltyTerm {
  const Instance* instance;
  const double* sqrt_penalty;  // shared, raised between rounds
  const double* extra;         // shared target slack, raised between rounds
  double top_y;
  // kInside only: the jaw, held fixed during a round (the point alone is the parameter), so that
  // a part pressing on the outline never inflates the jaw and the term stays cheap.
  const FacePoints* jaw = nullptr;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    T s;
    if (jaw != nullptr) {
      std::array<std::array<T, 2>, landmarks::kNumPoints> fixed;
      const T* ptrs[landmarks::kNumPoints];
      ptrs[0] = p[0];
      for (size_t k = 1; k < instance->points.size(); ++k) {
        const Eigen::Vector2d& x = (*jaw)[static_cast<size_t>(instance->points[k])];
        fixed[k] = {T(x.x()), T(x.y())};
        ptrs[k] = fixed[k].data();
      }
      s = Slack(*instance, ptrs, *extra, top_y);
    } else {
      s = Slack(*instance, p, *extra, top_y);
    }
    r[0] = Val(s) < 0 ? T(-*sqrt_penalty) * s : T(0);
    return true;
  }
};

}  // namespace

std::string_view ConstraintName(ConstraintKind kind) {
  switch (kind) {
    case ConstraintKind::kNonFinite: return "non_finite";
    case ConstraintKind::kMouthIntoNose: return "mouth_into_nose";
    case ConstraintKind::kMouthIntoChin: return "mouth_into_chin";
    case ConstraintKind::kLipsOverJaw: return "lips_over_jaw";
    case ConstraintKind::kBrowIntoEye: return "brow_into_eye";
    case ConstraintKind::kEyesOverlap: return "eyes_overlap";
    case ConstraintKind::kEyeIntoNose: return "eye_into_nose";
    case ConstraintKind::kOutsideFace: return "outside_face";
    case ConstraintKind::kSelfCrossing: return "self_crossing";
    case ConstraintKind::kPartsCross: return "parts_cross";
    case ConstraintKind::kLipsSwapped: return "lips_swapped";
  }
  return "unknown";
}

void ConstraintOptions::Check() const {
  const std::pair<const char*, double> fields[] = {
      {"mouth_nose_margin", mouth_nose_margin}, {"mouth_chin_margin", mouth_chin_margin},
      {"jaw_margin", jaw_margin},               {"brow_eye_margin", brow_eye_margin},
      {"eye_gap", eye_gap},                     {"eye_nose_margin", eye_nose_margin},
      {"outline_margin", outline_margin},       {"lip_margin", lip_margin}};
  for (const auto& [name, value] : fields) {
    Require(std::isfinite(value) && value >= 0 && value <= 1,
            std::string("constraint margin ") + name + " must be in [0, 1] IOD");
  }
}

void AdjustOptions::Check() const {
  constraints.Check();
  Require(std::isfinite(edge_weight) && edge_weight >= 0 && edge_weight <= 1e3,
          "adjust edge_weight must be in [0, 1000]");
  Require(std::isfinite(target_slack) && target_slack >= 0 && target_slack <= 0.1,
          "adjust target_slack must be in [0, 0.1] IOD");
  Require(std::isfinite(initial_penalty) && initial_penalty > 0 && initial_penalty <= 1e12,
          "adjust initial_penalty must be in (0, 1e12]");
  Require(std::isfinite(penalty_growth) && penalty_growth > 1 && penalty_growth <= 1e6,
          "adjust penalty_growth must be in (1, 1e6]");
  Require(max_rounds >= 1 && max_rounds <= 100, "adjust max_rounds must be in [1, 100]");
  Require(max_iterations >= 1 && max_iterations <= 10000,
          "adjust max_iterations must be in [1, 10000]");
}

std::string Describe(const Violation& v) {
  std::ostringstream os;
  os << ConstraintName(v.kind) << ": " << PartName(v.part_a);
  if (v.part_b != v.part_a) {
    os << (v.kind == ConstraintKind::kPartsCross ? " crosses " : " into ") << PartName(v.part_b);
  }
  os << ", points";
  for (int i : v.points) os << ' ' << i;
  os << ", by ";
  if (std::isfinite(v.amount_iod)) {
    os.precision(3);
    os << std::fixed << v.amount_iod << " IOD";
  } else {
    os << "(not finite)";
  }
  return os.str();
}

FaceFrame FaceFrame::Of(const Shape& s) {
  Require(FrameUsable(s), "face frame: the eye points are not finite or the IOD is zero");
  const Eigen::Vector2d el = s.MeanOf(PartPoints(Part::kEyeLeft));
  const Eigen::Vector2d er = s.MeanOf(PartPoints(Part::kEyeRight));
  const Eigen::Vector2d ex = (er - el).normalized();
  FaceFrame f;
  f.origin = 0.5 * (el + er);
  Eigen::Vector2d ey(-ex.y(), ex.x());
  const Eigen::Vector2d lower =
      (s[landmarks::kChin] + s.MeanOf(PartPoints(Part::kMouth)) + s[landmarks::kNoseBottom]) / 3.0;
  if (ey.dot(lower - f.origin) < 0) ey = -ey;
  const double iod = s.InterOcularDistance();
  f.face_from_shape.row(0) = ex.transpose() / iod;
  f.face_from_shape.row(1) = ey.transpose() / iod;
  return f;
}

Eigen::Vector2d FaceFrame::ToFace(const Eigen::Vector2d& x) const {
  return face_from_shape * (x - origin);
}

Eigen::Vector2d FaceFrame::FromFace(const Eigen::Vector2d& x_in_face) const {
  return origin + face_from_shape.inverse() * x_in_face;
}

std::vector<Violation> CheckConstraints(const Shape& shape, const ConstraintOptions& options) {
  options.Check();
  if (!FrameUsable(shape)) return NonFiniteViolation(shape);
  const FaceFrame frame = FaceFrame::Of(shape);
  const FacePoints q = ToFacePoints(shape, frame);
  return CheckFace(ShapeOf(q), q, Instances(options), TopY(q), nullptr);
}

std::array<double, kNumConstraintKinds> SmallestGaps(const Shape& shape) {
  std::array<double, kNumConstraintKinds> gaps;
  gaps.fill(kInf);
  gaps[static_cast<size_t>(ConstraintKind::kSelfCrossing)] = 0;
  gaps[static_cast<size_t>(ConstraintKind::kPartsCross)] = 0;
  gaps[static_cast<size_t>(ConstraintKind::kNonFinite)] = 0;
  if (!FrameUsable(shape)) {
    gaps[static_cast<size_t>(ConstraintKind::kNonFinite)] = -kInf;
    return gaps;
  }
  const FacePoints q = ToFacePoints(shape, FaceFrame::Of(shape));
  ConstraintOptions zero;
  zero.mouth_nose_margin = zero.mouth_chin_margin = zero.jaw_margin = zero.brow_eye_margin =
      zero.eye_gap = zero.eye_nose_margin = zero.outline_margin = zero.lip_margin = 0;
  const double top_y = TopY(q);
  for (const Instance& in : Instances(zero)) {
    double& g = gaps[static_cast<size_t>(in.kind)];
    g = std::min(g, EvalSlack(in, q, top_y));
  }
  for (const auto& c : landmarks::FindContourCrossings(ShapeOf(q))) {
    double& g = gaps[static_cast<size_t>(c.self() ? ConstraintKind::kSelfCrossing
                                                  : ConstraintKind::kPartsCross)];
    g = std::min(g, -CrossingDepth(q, c));
  }
  return gaps;
}

AdjustResult Adjust(const Shape& shape, const AdjustOptions& options) {
  options.Check();
  AdjustResult result;
  result.shape = shape;
  if (!FrameUsable(shape)) {
    result.before = result.after = NonFiniteViolation(shape);
    return result;
  }
  const FaceFrame frame = FaceFrame::Of(shape);
  const FacePoints q0 = ToFacePoints(shape, frame);
  // The outline's top is fixed from the input for the whole adjustment.
  const double top_y = TopY(q0);
  // A copy: the penalty terms point into it (the per-thread cache may be rebuilt meanwhile).
  const std::vector<Instance> instances = Instances(options.constraints);
  std::vector<landmarks::ContourCrossing> crossings;
  result.before = CheckFace(ShapeOf(q0), q0, instances, top_y, &crossings);
  if (result.before.empty()) return result;  // fast path: bit for bit the input

  FacePoints q = q0;
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<DataTerm, 2, 2>(
                                 new DataTerm{q0[static_cast<size_t>(i)]}),
                             nullptr, q[static_cast<size_t>(i)].data());
  }
  if (options.edge_weight > 0) {
    for (Part part : landmarks::kAllParts) {
      const auto pts = PartPoints(part);
      const size_t n = pts.size();
      const size_t edges = landmarks::PartIsClosed(part) ? n : n - 1;
      for (size_t k = 0; k < edges; ++k) {
        const size_t i = static_cast<size_t>(pts[k]), j = static_cast<size_t>(pts[(k + 1) % n]);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EdgeTerm, 2, 2, 2>(
                                     new EdgeTerm{q0[j] - q0[i], options.edge_weight}),
                                 nullptr, q[i].data(), q[j].data());
      }
    }
  }

  std::deque<Instance> surrogates;  // stable addresses: the terms point into it
  std::set<int> surrogate_parts;
  std::vector<char> active(instances.size(), 0);
  double sqrt_penalty = std::sqrt(options.initial_penalty);
  double extra = options.target_slack;
  FacePoints jaw_snapshot = q0;  // the jaw as the kInside terms see it, renewed each round
  auto add_term = [&](const Instance& in) {
    const bool inside = in.op == Op::kInside;
    auto* cost = new ceres::DynamicAutoDiffCostFunction<PenaltyTerm, 10>(new PenaltyTerm{
        &in, &sqrt_penalty, &extra, top_y, inside ? &jaw_snapshot : nullptr});
    std::vector<double*> blocks;
    for (size_t k = 0; k < (inside ? 1 : in.points.size()); ++k) {
      cost->AddParameterBlock(2);
      blocks.push_back(q[static_cast<size_t>(in.points[k])].data());
    }
    cost->SetNumResiduals(1);
    problem.AddResidualBlock(cost, nullptr, blocks);
  };
  // Activates the instances near or beyond their margin at the current q, and the surrogates of
  // the parts in `crossings`. Returns how many terms were added.
  auto activate = [&](const std::vector<landmarks::ContourCrossing>& cr) {
    int added = 0;
    for (size_t k = 0; k < instances.size(); ++k) {
      if (!active[k] && EvalSlack(instances[k], q, top_y) < kActiveBand) {
        active[k] = 1;
        add_term(instances[k]);
        ++added;
      }
    }
    for (const auto& c : cr) {
      if (!c.self()) {
        const int key = 100 + 10 * static_cast<int>(c.part_a) + static_cast<int>(c.part_b);
        if (surrogate_parts.insert(key).second) {
          const size_t first = surrogates.size();
          AddPairSurrogates(&surrogates, c.part_a, c.part_b);
          for (size_t k = first; k < surrogates.size(); ++k) add_term(surrogates[k]);
          added += static_cast<int>(surrogates.size() - first);
        }
      }
      for (Part part : {c.part_a, c.part_b}) {
        if (!surrogate_parts.insert(static_cast<int>(part)).second) continue;
        const size_t first = surrogates.size();
        AddSurrogates(&surrogates, part,
                      c.self() ? ConstraintKind::kSelfCrossing : ConstraintKind::kPartsCross);
        for (size_t k = first; k < surrogates.size(); ++k) add_term(surrogates[k]);
        added += static_cast<int>(surrogates.size() - first);
      }
    }
    return added;
  };
  activate(crossings);

  ceres::Solver::Options solver;
  // The Jacobian is sparse (a penalty row touches one vertex and at most one part's chain, of
  // 59 points), so the normal equations are factored sparsely: on the 170 broken
  // 3x merges of every 3rd LFPW face that took Adjust 192 ms mean / 1.9 s worst with DENSE_QR
  // (85 % of it in the QR) and 10 ms / 0.12 s this way, with the same faces left for the
  // caricature's back-off (bench/adjust_bench). Dense Cholesky if Ceres has no sparse library.
  solver.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    solver.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    solver.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  } else {
    solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  }
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  solver.num_threads = 1;
  solver.function_tolerance = 1e-10;
  solver.parameter_tolerance = 1e-10;
  solver.gradient_tolerance = 1e-12;

  std::vector<Violation> after = result.before;
  Shape adjusted = shape;
  for (int round = 1; round <= options.max_rounds; ++round) {
    result.rounds = round;
    jaw_snapshot = q;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    Require(summary.IsSolutionUsable(),
            "constraint adjustment: the solver failed: " + summary.message);
    // Displacements mapped back, so that points the solver left alone stay bit-exact.
    const Eigen::Matrix2d shape_from_face = frame.face_from_shape.inverse();
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      const Eigen::Vector2d d = q[static_cast<size_t>(i)] - q0[static_cast<size_t>(i)];
      adjusted[i] = d.isZero(0) ? shape[i] : Eigen::Vector2d(shape[i] + shape_from_face * d);
    }
    after = CheckConstraints(adjusted, options.constraints);
    if (after.empty()) break;
    // The check runs in the adjusted shape's own frame; the solver's frame is the input's. The
    // crossings to cure are found in the solver's frame.
    std::vector<landmarks::ContourCrossing> cr = landmarks::FindContourCrossings(ShapeOf(q));
    activate(cr);
    sqrt_penalty *= std::sqrt(options.penalty_growth);
    // A miss by rounding or by the frame moving with the eyes is cured by aiming further in.
    extra *= 2;
  }
  result.shape = adjusted;
  result.after = std::move(after);
  const double iod = shape.InterOcularDistance();
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const double d = (adjusted[i] - shape[i]).norm() / iod;
    result.max_displacement_iod = std::max(result.max_displacement_iod, d);
    if (d > 1e-6) ++result.moved_points;
  }
  return result;
}

AdjustResult AdjustOrThrow(const Shape& shape, const AdjustOptions& options) {
  AdjustResult r = Adjust(shape, options);
  if (!r.ok()) {
    std::string msg = "the face cannot be made sound (" + std::to_string(r.after.size()) +
                      " constraint violations left):";
    for (const Violation& v : r.after) msg += " [" + Describe(v) + "]";
    throw Error(msg);
  }
  return r;
}

nlohmann::json ToJson(const Violation& v) {
  nlohmann::json j;
  j["kind"] = std::string(ConstraintName(v.kind));
  j["parts"] = {std::string(PartName(v.part_a)), std::string(PartName(v.part_b))};
  j["points"] = v.points;
  if (std::isfinite(v.amount_iod)) {
    j["amount_iod"] = v.amount_iod;
  } else {
    j["amount_iod"] = nullptr;
  }
  return j;
}

nlohmann::json ToJson(const AdjustResult& r) {
  nlohmann::json j;
  j["ok"] = r.ok();
  j["before"] = nlohmann::json::array();
  for (const auto& v : r.before) j["before"].push_back(ToJson(v));
  j["after"] = nlohmann::json::array();
  for (const auto& v : r.after) j["after"].push_back(ToJson(v));
  j["max_displacement_iod"] = r.max_displacement_iod;
  j["moved_points"] = r.moved_points;
  j["rounds"] = r.rounds;
  return j;
}

}  // namespace expcap::caricature
