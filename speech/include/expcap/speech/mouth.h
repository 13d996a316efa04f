// Basic mouth shapes for any 59-point face (paper 5.1): the closed (relaxed) mouth and the five
// Japanese vowels a, i, u, e, o, derived from the face's own closed mouth.
//
// The expcap scheme tracks only the OUTER lip contour (points 47-58; point-scheme.md), so the lips
// are modelled on it. In the mouth frame (origin midway between the corners 47 and 53, x along the
// corner line, y perpendicular towards the chin, face units) a point at normalised abscissa
// s = 2x / W (-1 at 47, +1 at 53) lies on
//     upper outer lip  y(s) = -[share_up * O * g(s) + T_up * t(s) * (1 - s^2)] + dD_y
//     lower outer lip  y(s) = +[(1 - share_up) * O * g(s) + T_low * t(s) * (1 - s^2)] + dD_y
// with W the width, O the opening, T_up and T_low the thickness (vertical extent at the centre)
// of the upper and lower lip, g(s) = (1 - s^2)(1 - p_o s^2) the opening's profile and
// t(s) = 1 - p_t s^2 the thickness profile (p_o = p_t = 0 but for the rounded vowels u and o,
// whose opening and thickness shrink towards the corners: the pucker of 5.1 (4)).
//   * The closed mouth is O = 0, t = 1, W = W0: its quadratic approximation (T_up, T_low fitted by
//     least squares) plus Delta-D (dD, the closed mouth minus that approximation, kept per point)
//     is exactly the face's own mouth; Delta-D is added back to every shape (5.1 (4)).
//   * Opening, as the outer contour can measure it: the gap between the outer upper and lower lip
//     at the centre, minus the closed mouth's (MeasureOpening). At the centre t = 1 and g = 1 for
//     every vowel, so the measured opening is exactly O: the lips keep their own thickness at the
//     centre line (with the outer contour alone a thickness change there could not be told apart
//     from an opening); thickness changes show towards the corners (the pucker).
//   * An inner contour is not produced (the scheme has none); a drawing may place one at the
//     outer contour minus T * t(s) (1 - s^2) (InnerLips).
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "expcap/landmarks/shape.h"

namespace expcap::speech {

// Mouth shapes; the cue values of the --cues file. kRest is the relaxed mouth between utterances,
// kClosed the lips closed for p, b, m and N: both are the face's own closed mouth.
enum class Viseme { kRest, kClosed, kA, kI, kU, kE, kO };
inline constexpr std::array<Viseme, 7> kAllVisemes = {Viseme::kRest, Viseme::kClosed, Viseme::kA,
                                                      Viseme::kI,    Viseme::kU,      Viseme::kE,
                                                      Viseme::kO};
std::string_view VisemeName(Viseme v);  // "rest", "closed", "a", "i", "u", "e", "o"
Viseme VowelViseme(char vowel);         // 'a' -> kA, ...

// Where the mouth sits: origin midway between the corners, x_axis from corner 47 to 53, y_axis
// perpendicular to it pointing away from the nose (towards the chin). Face units.
struct MouthFrame {
  Eigen::Vector2d origin, x_axis, y_axis;
  Eigen::Vector2d ToFace(const Eigen::Vector2d& in_mouth) const {
    return origin + in_mouth.x() * x_axis + in_mouth.y() * y_axis;
  }
  Eigen::Vector2d ToMouth(const Eigen::Vector2d& in_face) const {
    const Eigen::Vector2d d = in_face - origin;
    return {d.dot(x_axis), d.dot(y_axis)};
  }
};
MouthFrame MouthFrameOf(const landmarks::Shape& face);

// The closed mouth's quadratic approximation and Delta-D (5.1 (4)).
struct ClosedMouth {
  MouthFrame frame;
  double width = 0;             // W0: corner to corner
  double upper_thickness = 0;   // T_up: fitted height of the upper outer lip above the corner line
  double lower_thickness = 0;   // T_low: fitted depth of the lower outer lip below it
  std::array<double, 12> s{};   // normalised abscissa of mouth points 47..58
  std::array<Eigen::Vector2d, 12> delta_d{};  // closed mouth minus its approximation (mouth frame)
  double thickness() const { return upper_thickness + lower_thickness; }
};
// Throws Error when the mouth is degenerate (corners coincide, a lip point beyond a corner).
ClosedMouth FitClosedMouth(const landmarks::Shape& face);

// Gap between the outer upper and lower lip at the centre (points 50 and 56 along the mouth's
// y axis) of `shape`, minus that of `closed`; face units.
double MeasureOpening(const landmarks::Shape& shape, const landmarks::Shape& closed);
double MeasureWidth(const landmarks::Shape& shape);  // |p53 - p47|

// Is the face's mouth open? The six shapes are built from the face's mouth taken as closed and
// relaxed (5.1 (3)); an open one (a photograph of an open smile) would be spoken "from the open
// mouth as if closed": every vowel opens further, and the closed shape stays open.
//   * With the inner lips (an iBUG 68-point .pts: inner 61-63 upper, 65-67 lower), the measure is
//     the gap between the inner lips at the centre (62 to 66, along the mouth's y axis) over the
//     lips' thickness there (outer 51 to 57 minus that gap): open above kOpenMouthGapRatio = 0.5,
//     i.e. the lips part by more than half their own thickness (on the 811 LFPW faces: 222 such;
//     a relaxed closed or barely parted mouth stays below).
//   * The expcap scheme itself has the outer contour only, where opening and thickness cannot be
//     told apart; there the measure is the outer height at the centre (50 to 56) over the width,
//     open above kOpenMouthOuterAspect = 0.6 (on LFPW: 21 of the 222 open mouths found, 2 of the
//     490 whose lips part by at most a quarter of their thickness flagged; an open smile widens
//     as it opens, so most open mouths are not found: speech/RealShapes.OpenMouthsOfLfpw...).
inline constexpr double kOpenMouthGapRatio = 0.5;
inline constexpr double kOpenMouthOuterAspect = 0.6;
struct OpenMouthCheck {
  bool open = false;
  double value = 0;      // the measure (gap / thickness, or outer height / width)
  double threshold = 0;  // what `value` is compared with
  bool inner_lips = false;  // measured on the inner lips (else the outer contour only)
};
// From the 68 iBUG points (image pixels); throws Error for another count or a degenerate mouth.
OpenMouthCheck CheckOpenMouth68(const std::vector<Eigen::Vector2d>& ibug68,
                                double threshold = kOpenMouthGapRatio);
// From the scheme's outer contour only.
OpenMouthCheck CheckOpenMouthOuter(const landmarks::Shape& face, double threshold = kOpenMouthOuterAspect);

// Population statistics of mouth width and lip thickness (5.1 (1)), as ratios to the
// inter-ocular distance so that faces of any size compare.
struct MouthPopulation {
  double width_mean = 0, width_std = 0;          // W0 / IOD
  double thickness_mean = 0, thickness_std = 0;  // (T_up + T_low) / IOD
  int count = 0;
  std::string provenance;
};
// From faces as they will be spoken (caricatures at the intensity in use). Faces whose mouth
// cannot be fitted are skipped; throws Error when fewer than 2 remain.
MouthPopulation MouthPopulationOf(const std::vector<landmarks::Shape>& faces, std::string provenance);
// The shipped statistics (provenance in the value).
const MouthPopulation& DefaultMouthPopulation();

// Memberships of small, medium, large (5.1 (2), Fig. 3): piecewise linear, mu_small = 1 at and
// below mean - std falling to 0 at the mean, mu_medium rising from mean - std to 1 at the mean and
// falling to 0 at mean + std, mu_large rising from the mean to 1 at and above mean + std. They
// sum to 1; the class is the largest (thresholds between classes at mean -+ std / 2).
struct Membership {
  double small = 0, medium = 0, large = 0;
};
Membership Classify(double value, double mean, double std);
// Eq. 3: F = sum mu_n omega_n / sum mu_n.
double ModificationParameter(const Membership& mu, const std::array<double, 3>& omega);

// The basis parameters of a non-exaggerated mouth for one vowel, relative to the closed mouth
// (5.1 (3)).
struct VowelBasis {
  double width = 1;    // W / W0
  double opening = 0;  // O / W0
  double pucker_opening = 0;    // p_o
  double pucker_thickness = 0;  // p_t
};

struct MouthOptions {
  // Vowel bases. Orders from the phonetics of Japanese vowels (Fukuda and Hiki 1982, the paper's
  // ref. [6]; the usual description of Japanese /a i u e o/): opening a > e > o > i > u (jaw
  // height: a open, e and o mid, i and u close, u the closest); width i and e widest (spread
  // lips), u and o narrowest (rounded), a in between. The numbers themselves are ours, chosen
  // inside those orders; Japanese u is compressed rather than protruded, so it narrows the mouth
  // most while its opening is the smallest.
  VowelBasis a{1.00, 0.40, 0.0, 0.0};
  VowelBasis i{1.10, 0.10, 0.0, 0.0};
  VowelBasis u{0.80, 0.06, 0.55, 0.45};
  VowelBasis e{1.06, 0.25, 0.0, 0.0};
  VowelBasis o{0.86, 0.20, 0.45, 0.35};
  // Share of the opening taken by the upper lip (the jaw lowers the lower lip; 5.1 keeps the mouth
  // between nose and chin).
  double upper_share = 0.3;
  // Weights omega_1..3 (small, medium, large) of eq. 3 for width, opening and thickness. Defaults:
  // a small mouth moves more than a medium one, a large (exaggerated) one less, so that a wide
  // caricature mouth does not run into the jaw and a small one still reads; thin lips pucker more
  // visibly than thick ones. Users may change them (--weights).
  std::array<double, 3> width_weights{1.2, 1.0, 0.8};
  std::array<double, 3> opening_weights{1.25, 1.0, 0.75};
  std::array<double, 3> thickness_weights{1.2, 1.0, 0.8};
  // When a shape breaks the layout (mouth above the nose base or below the chin, a lip point outside
  // the jaw; MouthLayoutProblem) or a drawing constraint of caricature/constraints.h
  // (CheckConstraints: mouth between nose and chin with margins, lips inside the jaw, no contour
  // crossing), its width change and opening are scaled down until it fits (5.1 (a), (b)). Each of
  // the two checks is held where the face itself passes it.
  bool fit_to_face = true;
  // A face that breaks the drawing constraints itself (an annotated face in a turned pose, a
  // caricature drawn with --no-adjust) is first made sound by caricature::Adjust, so that scaling
  // a shape back towards the closed mouth can always reach a sound shape. When false, or when the
  // adjustment fails, the face is kept as given and only MouthLayoutProblem is held.
  bool adjust_face = true;
  void Check() const;
  const VowelBasis& Basis(Viseme v) const;
};

// Parameters of one shape, face units.
struct LipParameters {
  double width = 0, opening = 0, pucker_opening = 0, pucker_thickness = 0;
};

// The six basic shapes of one face (5.1): built once, then Shape(v) for any viseme.
class MouthModel {
 public:
  // `face` is the caricature (or any 59-point face) with its mouth relaxed and closed.
  MouthModel(const landmarks::Shape& face, const MouthPopulation& population,
             const MouthOptions& options = {});

  const ClosedMouth& closed() const { return closed_; }
  // The face the shapes are built on: the one given, or its adjustment (adjust_face).
  const landmarks::Shape& face() const { return face_; }
  // The given face broke the drawing constraints and was adjusted (face() != the given face).
  bool face_adjusted() const { return face_adjusted_; }
  // The shapes are held to caricature::CheckConstraints (false: the face breaks them and could not
  // be adjusted, so only MouthLayoutProblem is held).
  bool constraints_held() const { return constraints_held_; }
  // How many of the seven shapes were scaled back (FitScale < 1) to fit.
  int shapes_scaled() const;
  Membership width_membership() const { return width_mu_; }
  Membership thickness_membership() const { return thickness_mu_; }
  double width_factor() const { return f_width_; }       // F for width
  double opening_factor() const { return f_opening_; }   // F for opening
  double thickness_factor() const { return f_thickness_; }  // F for thickness
  // The parameters of viseme v after the classification and the fit to the face.
  LipParameters Parameters(Viseme v) const { return params_[static_cast<size_t>(v)]; }
  // Scale in [0, 1] applied to v's change from the closed mouth so that it fits the face (1: none).
  double FitScale(Viseme v) const { return fit_scale_[static_cast<size_t>(v)]; }
  // The face with its mouth in shape v (other points unchanged).
  landmarks::Shape Shape(Viseme v) const { return shapes_[static_cast<size_t>(v)]; }
  // Mouth points (47..58) for any parameters.
  landmarks::Shape ShapeFor(const LipParameters& p) const;

 private:
  // Declared (so initialised) before face_, whose initialiser sets them.
  bool face_adjusted_ = false;
  bool constraints_held_ = false;
  landmarks::Shape face_;
  ClosedMouth closed_;
  MouthOptions options_;
  Membership width_mu_, thickness_mu_;
  double f_width_ = 1, f_opening_ = 1, f_thickness_ = 1;
  std::array<LipParameters, 7> params_{};
  std::array<double, 7> fit_scale_{};
  std::array<landmarks::Shape, 7> shapes_{};
};

// The layout rules of 5.1 (a), (b) for the mouth of `face`: every mouth point below the nose base
// (points 30-34) and above the chin (point 8) along the face's vertical (perpendicular to the eye
// line), and inside the jaw (the polygon of points 0-16 closed by 16-0); and the lips do not cross
// (upper outer contour above the lower at every abscissa). Empty when fine, else what is wrong.
std::string MouthLayoutProblem(const landmarks::Shape& face);

}  // namespace expcap::speech
