#include "expcap/speech/mouth.h"

#include <algorithm>
#include <cmath>

#include "expcap/base/error.h"
#include "expcap/caricature/constraints.h"
#include "expcap/landmarks/scheme.h"

namespace expcap::speech {
namespace {

constexpr int kFirstMouth = 47;  // mouth points 47..58 (scheme.h: kMouthCornerLeft)
constexpr int kNumMouth = 12;
// Outer upper lip 48..52 and lower lip 54..58 (corners 47, 53); pairs facing each other.
constexpr std::array<int, 5> kUpper = {48, 49, 50, 51, 52};
constexpr std::array<int, 5> kLower = {58, 57, 56, 55, 54};

bool IsUpper(int point) { return point >= 48 && point <= 52; }
bool IsLower(int point) { return point >= 54 && point <= 58; }

// The lips' profile 1 - s^2 between the corners; 0 beyond them, so that a lip point an
// exaggerated (caricature) mouth puts past its corner keeps its place in Delta-D and does not
// move against the opening.
double Profile(double s) { return std::max(0.0, 1 - s * s); }

bool InsidePolygon(const Eigen::Vector2d& p, const std::vector<Eigen::Vector2d>& poly) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

}  // namespace

std::string_view VisemeName(Viseme v) {
  switch (v) {
    case Viseme::kRest: return "rest";
    case Viseme::kClosed: return "closed";
    case Viseme::kA: return "a";
    case Viseme::kI: return "i";
    case Viseme::kU: return "u";
    case Viseme::kE: return "e";
    case Viseme::kO: return "o";
  }
  return "rest";
}

Viseme VowelViseme(char vowel) {
  switch (vowel) {
    case 'a': return Viseme::kA;
    case 'i': return Viseme::kI;
    case 'u': return Viseme::kU;
    case 'e': return Viseme::kE;
    case 'o': return Viseme::kO;
    default: throw std::logic_error(std::string("not a vowel: ") + vowel);
  }
}

MouthFrame MouthFrameOf(const landmarks::Shape& face) {
  const Eigen::Vector2d a = face[landmarks::kMouthCornerLeft], b = face[landmarks::kMouthCornerRight];
  Require(a.allFinite() && b.allFinite(), "the face's mouth corners are missing");
  const double w = (b - a).norm();
  Require(w > 1e-9 * std::max(1.0, a.norm()), "the face's mouth corners coincide");
  MouthFrame f;
  f.origin = 0.5 * (a + b);
  f.x_axis = (b - a) / w;
  f.y_axis = {-f.x_axis.y(), f.x_axis.x()};
  // Towards the chin; the nose base decides when the chin is level with the corner line.
  const Eigen::Vector2d down = face[landmarks::kChin] - face[landmarks::kNoseBottom];
  if (down.dot(f.y_axis) < 0) f.y_axis = -f.y_axis;
  return f;
}

ClosedMouth FitClosedMouth(const landmarks::Shape& face) {
  ClosedMouth c;
  c.frame = MouthFrameOf(face);
  c.width = (face[landmarks::kMouthCornerRight] - face[landmarks::kMouthCornerLeft]).norm();
  std::array<Eigen::Vector2d, kNumMouth> local;
  for (int j = 0; j < kNumMouth; ++j) {
    Require(face[kFirstMouth + j].allFinite(), "mouth point " + std::to_string(kFirstMouth + j) + " is missing");
    local[static_cast<size_t>(j)] = c.frame.ToMouth(face[kFirstMouth + j]);
    c.s[static_cast<size_t>(j)] = 2 * local[static_cast<size_t>(j)].x() / c.width;
    // Past the corners is possible in a caricature (exaggerated mouth shape, turned face); only a
    // point several half-widths out means the mouth has no sensible corner line.
    Require(std::abs(c.s[static_cast<size_t>(j)]) < 3,
            "mouth point " + std::to_string(kFirstMouth + j) + " lies far beyond the mouth corners");
  }
  // Least squares of y = -T_up (1 - s^2) over the upper lip and y = T_low (1 - s^2) over the lower.
  double up_num = 0, up_den = 0, low_num = 0, low_den = 0;
  for (int j = 0; j < kNumMouth; ++j) {
    const int point = kFirstMouth + j;
    const double g = Profile(c.s[static_cast<size_t>(j)]);
    const double y = local[static_cast<size_t>(j)].y();
    if (IsUpper(point)) up_num += -y * g, up_den += g * g;
    if (IsLower(point)) low_num += y * g, low_den += g * g;
  }
  Require(up_den > 0 && low_den > 0, "the mouth's lip points sit on its corners");
  c.upper_thickness = up_num / up_den;
  c.lower_thickness = low_num / low_den;
  for (int j = 0; j < kNumMouth; ++j) {
    const int point = kFirstMouth + j;
    const double g = Profile(c.s[static_cast<size_t>(j)]);
    const double approx = IsUpper(point) ? -c.upper_thickness * g : IsLower(point) ? c.lower_thickness * g : 0.0;
    c.delta_d[static_cast<size_t>(j)] = {0.0, local[static_cast<size_t>(j)].y() - approx};
  }
  return c;
}

double MeasureWidth(const landmarks::Shape& shape) {
  return (shape[landmarks::kMouthCornerRight] - shape[landmarks::kMouthCornerLeft]).norm();
}

double MeasureOpening(const landmarks::Shape& shape, const landmarks::Shape& closed) {
  const MouthFrame f = MouthFrameOf(closed);
  auto gap = [&](const landmarks::Shape& s) {
    return (s[landmarks::kLowerLipBottom] - s[landmarks::kUpperLipTop]).dot(f.y_axis);
  };
  return gap(shape) - gap(closed);
}

OpenMouthCheck CheckOpenMouth68(const std::vector<Eigen::Vector2d>& p, double threshold) {
  Require(p.size() == 68, "open-mouth check: expected the 68 iBUG points, got " + std::to_string(p.size()));
  for (const auto& q : p) Require(q.allFinite(), "open-mouth check: a point is not finite");
  // iBUG: outer corners 48, 54; outer top 51, bottom 57; inner top 62, bottom 66.
  const Eigen::Vector2d d = p[54] - p[48];
  Require(d.norm() > 0, "open-mouth check: the mouth corners coincide");
  const Eigen::Vector2d x = d.normalized(), y(-x.y(), x.x());
  const double outer = std::abs((p[57] - p[51]).dot(y));
  const double gap = std::max(0.0, (p[66] - p[62]).dot(y) * ((p[57] - p[51]).dot(y) < 0 ? -1 : 1));
  const double lips = outer - gap;
  OpenMouthCheck c;
  c.inner_lips = true;
  c.threshold = threshold;
  c.value = lips > 1e-9 * d.norm() ? gap / lips : (gap > 0 ? 1e9 : 0.0);
  c.open = c.value > threshold;
  return c;
}

OpenMouthCheck CheckOpenMouthOuter(const landmarks::Shape& face, double threshold) {
  const MouthFrame f = MouthFrameOf(face);
  OpenMouthCheck c;
  c.threshold = threshold;
  c.value = std::abs((face[landmarks::kLowerLipBottom] - face[landmarks::kUpperLipTop]).dot(f.y_axis)) /
            MeasureWidth(face);
  c.open = c.value > threshold;
  return c;
}

MouthPopulation MouthPopulationOf(const std::vector<landmarks::Shape>& faces, std::string provenance) {
  std::vector<double> w, t;
  for (const auto& face : faces) {
    try {
      const ClosedMouth c = FitClosedMouth(face);
      const double iod = face.InterOcularDistance();
      if (!(iod > 0) || !std::isfinite(c.thickness())) continue;
      w.push_back(c.width / iod);
      t.push_back(c.thickness() / iod);
    } catch (const Error&) {
      continue;  // a degenerate mouth says nothing about the population
    }
  }
  Require(w.size() >= 2, "mouth population: fewer than 2 faces with a usable mouth");
  auto mean_std = [](const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(v.size());
    double var = 0;
    for (double x : v) var += (x - m) * (x - m);
    return std::make_pair(m, std::sqrt(var / static_cast<double>(v.size() - 1)));
  };
  MouthPopulation p;
  std::tie(p.width_mean, p.width_std) = mean_std(w);
  std::tie(p.thickness_mean, p.thickness_std) = mean_std(t);
  p.count = static_cast<int>(w.size());
  p.provenance = std::move(provenance);
  return p;
}

Membership Classify(double value, double mean, double std) {
  Require(std::isfinite(value) && std::isfinite(mean) && std::isfinite(std) && std > 0,
          "mouth classification needs a finite value and a positive standard deviation");
  const double z = (value - mean) / std;  // -1: mean - std, 0: mean, +1: mean + std
  Membership m;
  m.small = std::clamp(-z, 0.0, 1.0);
  m.large = std::clamp(z, 0.0, 1.0);
  m.medium = 1 - m.small - m.large;
  return m;
}

double ModificationParameter(const Membership& mu, const std::array<double, 3>& omega) {
  const double sum = mu.small + mu.medium + mu.large;
  Require(sum > 0, "memberships are all zero");
  return (mu.small * omega[0] + mu.medium * omega[1] + mu.large * omega[2]) / sum;
}

void MouthOptions::Check() const {
  for (Viseme v : {Viseme::kA, Viseme::kI, Viseme::kU, Viseme::kE, Viseme::kO}) {
    const VowelBasis& b = Basis(v);
    const std::string name(VisemeName(v));
    Require(std::isfinite(b.width) && b.width >= 0.5 && b.width <= 2,
            "vowel " + name + ": width factor must be in [0.5, 2]");
    Require(std::isfinite(b.opening) && b.opening >= 0 && b.opening <= 1.5,
            "vowel " + name + ": opening must be in [0, 1.5] closed-mouth widths");
    Require(b.pucker_opening >= 0 && b.pucker_opening < 1 && b.pucker_thickness >= 0 &&
                b.pucker_thickness < 1,
            "vowel " + name + ": pucker must be in [0, 1)");
  }
  Require(upper_share >= 0 && upper_share <= 1, "upper lip's share of the opening must be in [0, 1]");
  for (const auto* w : {&width_weights, &opening_weights, &thickness_weights}) {
    for (double x : *w) {
      Require(std::isfinite(x) && x >= 0 && x <= 5, "mouth weights must be in [0, 5], got " + std::to_string(x));
    }
  }
}

const VowelBasis& MouthOptions::Basis(Viseme v) const {
  static const VowelBasis kClosedBasis{1.0, 0.0, 0.0, 0.0};
  switch (v) {
    case Viseme::kA: return a;
    case Viseme::kI: return i;
    case Viseme::kU: return u;
    case Viseme::kE: return e;
    case Viseme::kO: return o;
    default: return kClosedBasis;
  }
}

landmarks::Shape MouthModel::ShapeFor(const LipParameters& p) const {
  landmarks::Shape out = face_;
  const double share = options_.upper_share;
  for (int j = 0; j < kNumMouth; ++j) {
    const int point = kFirstMouth + j;
    const double s = closed_.s[static_cast<size_t>(j)];
    const double g = Profile(s) * (1 - p.pucker_opening * s * s);
    const double t = (1 - p.pucker_thickness * s * s) * Profile(s);
    double y = 0;
    if (IsUpper(point)) y = -(share * p.opening * g + closed_.upper_thickness * t);
    if (IsLower(point)) y = (1 - share) * p.opening * g + closed_.lower_thickness * t;
    const Eigen::Vector2d local = Eigen::Vector2d(s * p.width / 2, y) + closed_.delta_d[static_cast<size_t>(j)];
    out[point] = closed_.frame.ToFace(local);
  }
  return out;
}

namespace {

// The face as the shapes are built on: sound under the drawing constraints (adjusted if need be
// and allowed), or as given. Sets *adjusted and *held.
landmarks::Shape SoundFace(const landmarks::Shape& face, const MouthOptions& options, bool* adjusted,
                           bool* held) {
  *adjusted = false;
  *held = false;
  Require(face.AllFinite(), "the face has missing points");
  if (!options.fit_to_face) return face;
  if (caricature::CheckConstraints(face).empty()) {
    *held = true;
    return face;
  }
  if (!options.adjust_face) return face;
  const caricature::AdjustResult r = caricature::Adjust(face);
  if (!r.ok()) return face;
  *adjusted = true;
  *held = true;
  return r.shape;
}

}  // namespace

int MouthModel::shapes_scaled() const {
  return static_cast<int>(std::count_if(fit_scale_.begin(), fit_scale_.end(), [](double s) { return s < 1; }));
}

MouthModel::MouthModel(const landmarks::Shape& face, const MouthPopulation& population,
                       const MouthOptions& options)
    : face_(SoundFace(face, options, &face_adjusted_, &constraints_held_)),
      closed_(FitClosedMouth(face_)),
      options_(options) {
  options_.Check();
  const double iod = face.InterOcularDistance();
  Require(iod > 0, "the face's eye corners coincide");
  // 5.1 (1)-(2): classify the width and the thickness against the population, eq. 3 for F.
  width_mu_ = Classify(closed_.width / iod, population.width_mean, population.width_std);
  thickness_mu_ = Classify(closed_.thickness() / iod, population.thickness_mean, population.thickness_std);
  f_width_ = ModificationParameter(width_mu_, options_.width_weights);
  f_opening_ = ModificationParameter(width_mu_, options_.opening_weights);
  f_thickness_ = ModificationParameter(thickness_mu_, options_.thickness_weights);

  // A shape fits when it keeps speech's layout and the drawing constraints (caricature/
  // constraints.h), so that a scaled-back shape is never worse than the face: lambda = 0 (the
  // face's own mouth) always fits.
  // Each check is held where the face itself passes it (a turned caricature may meet the
  // constraints while its mouth corner rises above the nose base along the eye-line vertical).
  const bool layout_held = MouthLayoutProblem(face_).empty();
  auto fits = [&](const landmarks::Shape& shape) {
    return (!layout_held || MouthLayoutProblem(shape).empty()) &&
           (!constraints_held_ || caricature::CheckConstraints(shape).empty());
  };
  const bool closed_fits = layout_held || constraints_held_;
  for (Viseme v : kAllVisemes) {
    const VowelBasis& b = options_.Basis(v);
    // 5.1 (3): from the closed mouth's width; lambda scales the change from the closed mouth.
    auto params = [&](double lambda) {
      LipParameters p;
      p.width = closed_.width * (1 + lambda * f_width_ * (b.width - 1));
      p.opening = lambda * closed_.width * b.opening * f_opening_;
      p.pucker_opening = lambda * b.pucker_opening;
      p.pucker_thickness = lambda * std::min(0.95, b.pucker_thickness * f_thickness_);
      return p;
    };
    double lambda = 1;
    // 5.1 (a), (b): the largest lambda whose shape fits (bisection; lambda = 0 is the face's own
    // mouth; when the face passes neither check, nothing is scaled).
    if (options_.fit_to_face && closed_fits && !fits(ShapeFor(params(1)))) {
      double lo = 0, hi = 1;
      for (int k = 0; k < 30; ++k) {
        const double mid = 0.5 * (lo + hi);
        (fits(ShapeFor(params(mid))) ? lo : hi) = mid;
      }
      lambda = lo;
    }
    const size_t k = static_cast<size_t>(v);
    params_[k] = params(lambda);
    fit_scale_[k] = lambda;
    // lambda 0 is the face's own mouth: taken as it is (ShapeFor reproduces it only to 1e-9).
    shapes_[k] = lambda > 0 ? ShapeFor(params_[k]) : face_;
  }
}

std::string MouthLayoutProblem(const landmarks::Shape& face) {
  // The face's vertical: perpendicular to the eye line, pointing towards the chin.
  const Eigen::Vector2d eye = face[landmarks::kOuterEyeCornerRight] - face[landmarks::kOuterEyeCornerLeft];
  Eigen::Vector2d down = Eigen::Vector2d(-eye.y(), eye.x()).normalized();
  if ((face[landmarks::kChin] - face[landmarks::kNoseBottom]).dot(down) < 0) down = -down;
  double nose = -1e300;
  for (int k : landmarks::PartPoints(landmarks::Part::kNose)) {
    if (k >= 30) nose = std::max(nose, face[k].dot(down));  // the nose base 30-34
  }
  const double chin = face[landmarks::kChin].dot(down);
  std::vector<Eigen::Vector2d> jaw;
  for (int k : landmarks::PartPoints(landmarks::Part::kJaw)) jaw.push_back(face[k]);
  for (int k : landmarks::PartPoints(landmarks::Part::kMouth)) {
    const double h = face[k].dot(down);
    if (!(h > nose)) return "mouth point " + std::to_string(k) + " is not below the nose";
    if (!(h < chin)) return "mouth point " + std::to_string(k) + " is not above the chin";
    if (!InsidePolygon(face[k], jaw)) return "mouth point " + std::to_string(k) + " is outside the jaw";
  }
  const MouthFrame f = MouthFrameOf(face);
  for (size_t k = 0; k < kUpper.size(); ++k) {
    if (!(f.ToMouth(face[kUpper[k]]).y() < f.ToMouth(face[kLower[k]]).y())) {
      return "the lips cross (points " + std::to_string(kUpper[k]) + " and " + std::to_string(kLower[k]) + ")";
    }
  }
  return "";
}

}  // namespace expcap::speech
