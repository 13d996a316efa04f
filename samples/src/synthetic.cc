// The geometry of the synthetic faces: the mean neutral face, the expression recipes, the people
// drawn around them, clip options and timing. Rendering is in clip_generator.cc.
#include "expcap/samples/synthetic.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <nlohmann/json.hpp>

#include "expcap/base/error.h"
#include "geometry.h"

namespace expcap::samples {
namespace {

using landmarks::Affine2d;
using landmarks::kNumPoints;
using landmarks::Part;
using landmarks::Shape;
using internal::InPart;
using internal::NameHas;

// Mean neutral face in IOD units, face frame (origin at the midpoint of points 35 and 44, x
// towards 44, y down, |p35 - p44| = 1). Computed once (offline) from the 811 LFPW training
// annotations in shared/data/shapes/lfpw_train_68pt: iBUG-68 mapped to the 59 points, each shape
// brought into the face frame, generalised Procrustes (similarity) alignment to the running mean
// for 10 iterations, then made left-right symmetric by averaging with its mirror image and
// brought back into the face frame. Numbers only; no annotation is part of the project.
constexpr double kMeanNeutral[kNumPoints][2] = {
    {-0.8311, +0.0169}, {-0.8271, +0.2352}, {-0.8030, +0.4552}, {-0.7590, +0.6734},
    {-0.6760, +0.8765}, {-0.5476, +1.0553}, {-0.3901, +1.2087}, {-0.2099, +1.3338},
    {+0.0000, +1.3685}, {+0.2099, +1.3338}, {+0.3901, +1.2087}, {+0.5476, +1.0553},
    {+0.6760, +0.8765}, {+0.7590, +0.6734}, {+0.8030, +0.4552}, {+0.8271, +0.2352},
    {+0.8311, +0.0169}, {-0.6639, -0.1737}, {-0.5567, -0.2516}, {-0.4197, -0.2687},
    {-0.2799, -0.2454}, {-0.1439, -0.1902}, {+0.1439, -0.1902}, {+0.2799, -0.2454},
    {+0.4197, -0.2687}, {+0.5567, -0.2516}, {+0.6639, -0.1737}, {+0.0000, -0.0142},
    {+0.0000, +0.2816}, {+0.0000, +0.4326}, {-0.1584, +0.5191}, {-0.0825, +0.5501},
    {+0.0000, +0.5798}, {+0.0825, +0.5501}, {+0.1584, +0.5191}, {-0.5000, +0.0000},
    {-0.4169, -0.0547}, {-0.3093, -0.0523}, {-0.2259, +0.0175}, {-0.3219, +0.0436},
    {-0.4243, +0.0416}, {+0.2259, +0.0175}, {+0.3093, -0.0523}, {+0.4169, -0.0547},
    {+0.5000, +0.0000}, {+0.4243, +0.0416}, {+0.3219, +0.0436}, {-0.3165, +0.8039},
    {-0.2027, +0.7525}, {-0.0842, +0.7281}, {+0.0000, +0.7487}, {+0.0842, +0.7281},
    {+0.2027, +0.7525}, {+0.3165, +0.8039}, {+0.2077, +0.9167}, {+0.0920, +0.9642},
    {+0.0000, +0.9731}, {-0.0920, +0.9642}, {-0.2077, +0.9167}};

bool IsBrow(int i) { return InPart(i, Part::kBrowLeft) || InPart(i, Part::kBrowRight); }
bool IsEye(int i) { return InPart(i, Part::kEyeLeft) || InPart(i, Part::kEyeRight); }
bool IsEyeCorner(int i) { return IsEye(i) && NameHas(i, "corner"); }
bool IsUpperLid(int i) { return IsEye(i) && NameHas(i, "upper"); }
bool IsLowerLid(int i) { return IsEye(i) && NameHas(i, "lower"); }
bool IsMouthCorner(int i) { return InPart(i, Part::kMouth) && NameHas(i, "corner"); }
bool IsUpperLip(int i) { return InPart(i, Part::kMouth) && NameHas(i, "upper"); }
bool IsLowerLip(int i) { return InPart(i, Part::kMouth) && NameHas(i, "lower"); }

// Geometry of the mean face that the recipes below are written in.
struct MeanFrame {
  Shape m = MeanNeutralShape();
  double mouth_cx, mouth_hw, jaw_top_y, chin_y;
  std::array<double, 2> brow_inner_x{}, brow_outer_x{};  // [left, right]
  MeanFrame() {
    mouth_cx = 0.5 * (m[landmarks::kMouthCornerLeft].x() + m[landmarks::kMouthCornerRight].x());
    mouth_hw = 0.5 * (m[landmarks::kMouthCornerRight].x() - m[landmarks::kMouthCornerLeft].x());
    const auto jaw = landmarks::PartPoints(Part::kJaw);
    jaw_top_y = 0.5 * (m[jaw.front()].y() + m[jaw.back()].y());
    chin_y = m[landmarks::kChin].y();
    for (int side = 0; side < 2; ++side) {
      const auto pts = landmarks::PartPoints(side == 0 ? Part::kBrowLeft : Part::kBrowRight);
      for (int i : pts) {
        if (NameHas(i, "inner")) brow_inner_x[static_cast<size_t>(side)] = m[i].x();
        if (NameHas(i, "outer")) brow_outer_x[static_cast<size_t>(side)] = m[i].x();
      }
    }
  }
  // Mouth points: -1 at the image-left corner, 0 at the centre, +1 at the image-right corner.
  double MouthT(int i) const { return (m[i].x() - mouth_cx) / mouth_hw; }
  // Jaw points: 0 at ear level .. 1 at the chin, shaped like a jaw hinging near the ears.
  double JawWeight(int i) const {
    const double w = std::clamp((m[i].y() - jaw_top_y) / (chin_y - jaw_top_y), 0.0, 1.0);
    return std::pow(w, 1.5);
  }
  // Brow points: 0 at the outer end .. 1 at the inner end.
  double BrowB(int i) const {
    const size_t side = InPart(i, Part::kBrowLeft) ? 0 : 1;
    return (m[i].x() - brow_outer_x[side]) / (brow_inner_x[side] - brow_outer_x[side]);
  }
  // Unit x direction towards the face's vertical midline for point i (+1 left half, -1 right).
  double Inward(int i) const { return m[i].x() < 0 ? 1.0 : -1.0; }
};

const MeanFrame& Mean() {
  static const MeanFrame frame;
  return frame;
}

// The recipes (facial action patterns of the usual descriptions, e.g. Ekman & Friesen's FACS
// prototypes), displacement at apex in IOD units, face frame (y down: negative dy is up).
Shape MakeMeanDisplacement(Expression e) {
  const MeanFrame& f = Mean();
  Shape d = Shape::Zero();
  for (int i = 0; i < kNumPoints; ++i) {
    Eigen::Vector2d& v = d[i];
    const bool mouth = InPart(i, Part::kMouth);
    const double t = mouth ? f.MouthT(i) : 0.0;
    const double centre = 1.0 - t * t;  // 1 at the mouth centre, 0 at the corners
    switch (e) {
      case Expression::kNeutral:
        break;
      case Expression::kHappiness:
        // AU12 lip-corner puller: corners up and out; AU6 cheek raiser lifts the lower lids.
        if (mouth) {
          v.x() += 0.07 * t;
          v.y() += -0.09 * t * t;
          if (IsUpperLip(i)) v.y() += -0.01 * centre;
          if (IsLowerLip(i)) v.y() += 0.015 * centre;
        }
        if (IsLowerLid(i)) v.y() += -0.018;
        if (IsEyeCorner(i)) v.y() += -0.006;
        if (IsUpperLid(i)) v.y() += 0.006;
        if (NameHas(i, "wing")) v += Eigen::Vector2d(-0.015 * f.Inward(i), -0.01);
        if (NameHas(i, "nose_base")) v.y() += -0.006;
        if (InPart(i, Part::kJaw)) v.y() += 0.015 * f.JawWeight(i);
        break;
      case Expression::kAnger:
        // AU4 brow lowerer (down and together, inner ends most), AU7 lid tightener, AU24 lip
        // presser (lips thinner, corners slightly in), AU9/10 hint at the nose wings.
        if (IsBrow(i)) {
          const double b = f.BrowB(i);
          v += Eigen::Vector2d(0.045 * b * f.Inward(i), 0.03 + 0.05 * b);
        }
        if (IsUpperLid(i)) v.y() += 0.02;
        if (IsLowerLid(i)) v.y() += -0.01;
        if (IsUpperLip(i)) v.y() += 0.005 + 0.015 * centre;
        if (IsLowerLip(i)) v.y() += -0.005 - 0.02 * centre;
        if (IsMouthCorner(i)) v += Eigen::Vector2d(-0.02 * t, 0.01);
        if (NameHas(i, "wing")) v += Eigen::Vector2d(-0.01 * f.Inward(i), -0.012);
        if (NameHas(i, "bridge_top")) v.y() += 0.01;
        break;
      case Expression::kFear:
        // AU1+2+4 brows raised and drawn together, AU5 upper lid raiser, AU20 lip stretcher,
        // AU26 jaw slightly dropped.
        if (IsBrow(i)) {
          const double b = f.BrowB(i);
          v += Eigen::Vector2d(0.035 * b * f.Inward(i), -0.04 - 0.05 * b);
        }
        if (IsUpperLid(i)) v.y() += -0.045;
        if (IsLowerLid(i)) v.y() += -0.005;
        if (mouth) {
          v.x() += 0.06 * t;
          if (IsMouthCorner(i)) v.y() += 0.02;
          if (IsUpperLip(i)) v.y() += -0.01 * centre;
          if (IsLowerLip(i)) v.y() += 0.06;
        }
        if (InPart(i, Part::kJaw)) v.y() += 0.06 * f.JawWeight(i);
        break;
      case Expression::kSurprise:
        // AU1+2 brows raised (arched), AU5 eyes wide open, AU26/27 jaw dropped, lips rounded.
        if (IsBrow(i)) {
          const double b = f.BrowB(i);
          v.y() += -0.09 - 0.03 * std::sin(std::numbers::pi * b);
        }
        if (IsUpperLid(i)) v.y() += -0.05;
        if (IsLowerLid(i)) v.y() += 0.01;
        if (InPart(i, Part::kJaw)) v.y() += 0.28 * f.JawWeight(i);
        if (mouth) {
          if (IsLowerLip(i)) v += Eigen::Vector2d(-0.03 * t, 0.26 * (1.0 - 0.35 * t * t));
          if (IsMouthCorner(i)) v += Eigen::Vector2d(-0.04 * t, 0.12);
          if (IsUpperLip(i)) v += Eigen::Vector2d(-0.02 * t, -0.02 * centre);
        }
        break;
    }
  }
  return d;
}

double Uniform(cv::RNG& rng, double lo, double hi) { return rng.uniform(lo, hi); }

cv::Vec3b Jitter(cv::RNG& rng, cv::Vec3b c, double amount) {
  cv::Vec3b out;
  const double common = rng.uniform(-amount, amount);
  for (int ch = 0; ch < 3; ++ch) {
    const double v = c[ch] * (1.0 + common + rng.uniform(-0.3 * amount, 0.3 * amount));
    out[ch] = cv::saturate_cast<uchar>(v);
  }
  return out;
}

// Brings a shape into the face frame: origin at the midpoint of the outer eye corners, x along
// them; keeps its scale.
Shape ToFaceFrame(const Shape& s) {
  const Eigen::Vector2d a = s[landmarks::kOuterEyeCornerLeft];
  const Eigen::Vector2d b = s[landmarks::kOuterEyeCornerRight];
  const Eigen::Vector2d origin = 0.5 * (a + b);
  const Eigen::Vector2d x = (b - a).normalized();
  Shape out;
  for (int i = 0; i < kNumPoints; ++i) {
    const Eigen::Vector2d p = s[i] - origin;
    out[i] = Eigen::Vector2d(p.dot(x), -x.y() * p.x() + x.x() * p.y());
  }
  return out;
}

void ScaleAbout(Shape& s, std::span<const int> pts, const Eigen::Vector2d& c, double sx,
                double sy) {
  for (int i : pts) s[i] = c + Eigen::Vector2d(sx * (s[i].x() - c.x()), sy * (s[i].y() - c.y()));
}

}  // namespace

std::string_view ExpressionName(Expression e) {
  switch (e) {
    case Expression::kNeutral: return "neutral";
    case Expression::kHappiness: return "happiness";
    case Expression::kAnger: return "anger";
    case Expression::kFear: return "fear";
    case Expression::kSurprise: return "surprise";
  }
  return "unknown";
}

std::optional<Expression> ExpressionFromName(std::string_view name) {
  for (Expression e : kAllExpressions) {
    if (ExpressionName(e) == name) return e;
  }
  return std::nullopt;
}

Shape MeanNeutralShape() {
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = Eigen::Vector2d(kMeanNeutral[i][0], kMeanNeutral[i][1]);
  return s;
}

Shape MeanExpressionDisplacement(Expression e) {
  static const std::array<Shape, kNumExpressions> table = [] {
    std::array<Shape, kNumExpressions> t;
    for (Expression x : kAllExpressions) t[static_cast<size_t>(x)] = MakeMeanDisplacement(x);
    return t;
  }();
  return table[static_cast<size_t>(e)];
}

Person MakePerson(int id, uint64_t seed, double iod_px) {
  Require(std::isfinite(iod_px) && iod_px >= 10.0 && iod_px <= 1000.0,
          "MakePerson: iod_px must be in [10, 1000] pixels, got " + std::to_string(iod_px));
  Person p;
  p.id = id;
  p.seed = seed;
  p.face_scale_px = iod_px;
  cv::RNG rng(internal::MixSeed(seed, 0x5eed0000ULL + static_cast<uint64_t>(id)));

  // Geometry: part shapes and arrangement around the mean face (IOD units).
  Shape s = MeanNeutralShape();
  const double eye_w = Uniform(rng, 0.88, 1.12), eye_h = Uniform(rng, 0.8, 1.25);
  const double eye_spacing = Uniform(rng, -0.05, 0.05);
  for (Part part : {Part::kEyeLeft, Part::kEyeRight}) {
    const auto pts = landmarks::PartPoints(part);
    ScaleAbout(s, pts, s.MeanOf(pts), eye_w, eye_h);
    const double dir = part == Part::kEyeLeft ? -1.0 : 1.0;
    for (int i : pts) s[i].x() += dir * eye_spacing;
  }
  const double brow_height = Uniform(rng, -0.05, 0.05), brow_arch = Uniform(rng, -0.025, 0.04);
  const double brow_tilt = Uniform(rng, -0.03, 0.03), brow_gap = Uniform(rng, -0.03, 0.03);
  for (int i = 0; i < kNumPoints; ++i) {
    if (!IsBrow(i)) continue;
    const double b = Mean().BrowB(i);
    s[i].y() += -brow_height - brow_arch * std::sin(std::numbers::pi * b) + brow_tilt * (1.0 - b);
    s[i].x() += -Mean().Inward(i) * brow_gap * b + Mean().Inward(i) * -eye_spacing * 0.5;
  }
  const double nose_length = Uniform(rng, -0.07, 0.07), nose_width = Uniform(rng, 0.85, 1.18);
  for (int i : landmarks::PartPoints(Part::kNose)) {
    if (NameHas(i, "bridge_top")) continue;
    s[i].y() += NameHas(i, "bridge") ? 0.5 * nose_length : nose_length;
    if (NameHas(i, "wing") || NameHas(i, "base")) s[i].x() *= nose_width;
  }
  const double mouth_width = Uniform(rng, 0.88, 1.12), lip_thickness = Uniform(rng, 0.8, 1.25);
  const double mouth_shift = Uniform(rng, -0.03, 0.05) + 0.6 * nose_length;
  {
    const auto pts = landmarks::PartPoints(Part::kMouth);
    const double line_y = 0.5 * (s[landmarks::kMouthCornerLeft].y() +
                                 s[landmarks::kMouthCornerRight].y());
    for (int i : pts) {
      s[i].x() *= mouth_width;
      if (!IsMouthCorner(i)) s[i].y() = line_y + lip_thickness * (s[i].y() - line_y);
      s[i].y() += mouth_shift;
    }
  }
  const double jaw_width = Uniform(rng, 0.9, 1.1), chin_length = Uniform(rng, -0.06, 0.09);
  for (int i : landmarks::PartPoints(Part::kJaw)) {
    const double w = Mean().JawWeight(i);
    s[i].x() *= 1.0 + (jaw_width - 1.0) * (0.5 + 0.5 * std::min(1.0, 3.0 * w));
    s[i].y() += (chin_length + 0.5 * mouth_shift) * w;
  }
  // A little asymmetry everywhere, as in every real face.
  for (int i = 0; i < kNumPoints; ++i) {
    s[i] += Eigen::Vector2d(rng.gaussian(0.005), rng.gaussian(0.005));
  }
  p.neutral_in_face = ToFaceFrame(s) * iod_px;

  // Dynamics and personal style.
  p.expression_gain = Uniform(rng, 0.8, 1.2);
  p.onset_delay_s = Uniform(rng, 0.1, 0.45);
  p.speed = Uniform(rng, 0.8, 1.25);
  for (Expression e : kAllExpressions) {
    const Shape mean = MeanExpressionDisplacement(e);
    Shape style = Shape::Zero();
    for (Part part : landmarks::kAllParts) {
      // A per-part linear distortion of the mean motion (near identity): who raises the brows
      // more than widening, whose smile is lopsided...
      Eigen::Matrix2d m;
      m << rng.gaussian(0.08), rng.gaussian(0.04), rng.gaussian(0.04), rng.gaussian(0.08);
      const double lopsided = rng.gaussian(0.06);
      for (int i : landmarks::PartPoints(part)) {
        const double side = mean[i].norm() > 0 ? (s[i].x() < 0 ? -1.0 : 1.0) : 0.0;
        style[i] = m * mean[i] + lopsided * side * mean[i];
        style[i] += 0.05 * mean[i].norm() * Eigen::Vector2d(rng.gaussian(1.0), rng.gaussian(1.0));
      }
    }
    p.style_in_iod[static_cast<size_t>(e)] = style;
  }

  // Appearance.
  static const cv::Vec3b kSkins[] = {{185, 200, 235}, {160, 185, 225}, {130, 160, 210},
                                         {110, 150, 190}, {90, 125, 175},  {70, 100, 150},
                                         {50, 72, 112}};
  static const cv::Vec3b kHairs[] = {{28, 28, 32},  {35, 50, 70},    {50, 75, 110},
                                         {95, 155, 200}, {40, 60, 130}, {150, 150, 155}};
  static const cv::Vec3b kIrises[] = {{40, 70, 110}, {60, 110, 120}, {165, 125, 80},
                                          {90, 130, 90}, {130, 130, 120}};
  static const cv::Vec3b kBackgrounds[] = {{150, 100, 60}, {130, 120, 50}, {70, 130, 60},
                                               {140, 125, 115}, {130, 70, 90}, {170, 150, 110}};
  Appearance& look = p.look;
  look.skin = Jitter(rng, kSkins[rng.uniform(0, 7)], 0.06);
  look.hair = Jitter(rng, kHairs[rng.uniform(0, 6)], 0.1);
  // Brows are darker than the hair (light hair has darker brows) and than the skin, so they
  // always stand out.
  static const cv::Vec3b kDarkBrown(38, 48, 66);
  for (int ch = 0; ch < 3; ++ch) {
    look.brow[ch] = cv::saturate_cast<uchar>(
        std::min(0.45 * look.hair[ch] + 0.55 * kDarkBrown[ch], 0.5 * look.skin[ch]));
  }
  look.iris = Jitter(rng, kIrises[rng.uniform(0, 5)], 0.1);
  look.lips = cv::Vec3b(cv::saturate_cast<uchar>(look.skin[0] * 0.72),
                        cv::saturate_cast<uchar>(look.skin[1] * 0.66),
                        cv::saturate_cast<uchar>(look.skin[2] * 0.95));
  const int bg_a = rng.uniform(0, 6);
  look.background_a = Jitter(rng, kBackgrounds[bg_a], 0.1);
  look.background_b = Jitter(rng, kBackgrounds[(bg_a + 1 + rng.uniform(0, 5)) % 6], 0.1);
  look.freckles = rng.uniform(0.0, 1.0) < 0.35 ? rng.uniform(0.2, 1.0) : 0.0;
  look.skin_roughness = Uniform(rng, 0.8, 1.3);
  look.brow_thickness = Uniform(rng, 0.75, 1.3);
  look.hair_length = Uniform(rng, 0.5, 1.6);
  return p;
}

Person MakePhotoPerson(int id, uint64_t seed, const cv::Mat& photo_bgr,
                       const Shape& points_in_photo, double iod_px, std::string name) {
  Require(!photo_bgr.empty() && photo_bgr.type() == CV_8UC3,
          "photo person: expected a non-empty 8-bit BGR photo");
  Require(points_in_photo.AllFinite(), "photo person: the photo's points are not all finite");
  Person p = MakePerson(id, seed, iod_px);
  const Eigen::Vector2d a = points_in_photo[landmarks::kOuterEyeCornerLeft];
  const Eigen::Vector2d b = points_in_photo[landmarks::kOuterEyeCornerRight];
  const double iod = (b - a).norm();
  Require(iod >= 10.0, "photo person: the photo's outer eye corners are " + std::to_string(iod) +
                           " px apart (at least 10 needed)");
  for (int i = 0; i < kNumPoints; ++i) {
    const Eigen::Vector2d& q = points_in_photo[i];
    Require(q.x() >= 0 && q.y() >= 0 && q.x() <= photo_bgr.cols - 1 && q.y() <= photo_bgr.rows - 1,
            "photo person: point " + std::to_string(i) + " is outside the photo");
  }
  // Face frame (ToFaceFrame's): origin at the outer eye corners' midpoint, x along them, scaled.
  const Eigen::Vector2d x = (b - a) / iod, origin = 0.5 * (a + b);
  const double s = iod_px / iod;
  Affine2d face_from_photo;
  face_from_photo.leftCols<2>() << s * x.x(), s * x.y(), -s * x.y(), s * x.x();
  face_from_photo.col(2) = -face_from_photo.leftCols<2>() * origin;
  p.neutral_in_face = landmarks::Apply(face_from_photo, points_in_photo);
  p.photo_from_face = landmarks::Inverse(face_from_photo);
  p.photo_bgr = photo_bgr;
  p.photo_name = std::move(name);
  return p;
}

Shape PersonExpressionDisplacement(const Person& person, Expression e, double intensity) {
  // Intensities above 1 extrapolate the motion (paper 6.3); anything non-finite is an error.
  Require(std::isfinite(intensity) && std::abs(intensity) <= 10.0,
          "expression intensity must be finite and in [-10, 10], got " + std::to_string(intensity));
  const double iod = person.neutral_in_face.InterOcularDistance();
  const Shape unit = MeanExpressionDisplacement(e) * person.expression_gain +
                     person.style_in_iod[static_cast<size_t>(e)];
  return unit * (iod * intensity);
}

void HeadMotion::Check() const {
  Require(std::isfinite(translation_px) && translation_px >= 0 && translation_px <= 500,
          "head motion: translation_px must be in [0, 500], got " + std::to_string(translation_px));
  Require(std::isfinite(rotation_deg) && rotation_deg >= 0 && rotation_deg <= 45,
          "head motion: rotation_deg must be in [0, 45], got " + std::to_string(rotation_deg));
  Require(std::isfinite(scale) && scale >= 0 && scale <= 0.5,
          "head motion: scale must be in [0, 0.5], got " + std::to_string(scale));
  Require(std::isfinite(period_s) && period_s > 0.1,
          "head motion: period_s must be > 0.1 s, got " + std::to_string(period_s));
}

void ClipOptions::Check() const {
  Require(width >= 64 && width <= 4096 && width % 2 == 0,
          "clip: width must be even and in [64, 4096], got " + std::to_string(width));
  Require(height >= 64 && height <= 4096 && height % 2 == 0,
          "clip: height must be even and in [64, 4096], got " + std::to_string(height));
  Require(frames >= 1 && frames <= 100000,
          "clip: frames must be in [1, 100000], got " + std::to_string(frames));
  Require(std::isfinite(fps) && fps >= 1 && fps <= 240,
          "clip: fps must be in [1, 240], got " + std::to_string(fps));
  Require(std::isfinite(iod_px) && iod_px >= 20 && iod_px <= 1000,
          "clip: iod_px must be in [20, 1000], got " + std::to_string(iod_px));
  Require(iod_px * 3.0 <= std::min(width, height) * 1.0 + 1e-9,
          "clip: iod_px " + std::to_string(iod_px) + " too large for a " + std::to_string(width) +
              "x" + std::to_string(height) + " frame (the face needs about 3 IOD of height)");
  head.Check();
  Require(std::isfinite(lighting_drift) && lighting_drift >= 0 && lighting_drift <= 1,
          "clip: lighting_drift must be in [0, 1], got " + std::to_string(lighting_drift));
  Require(std::isfinite(noise_sigma) && noise_sigma >= 0 && noise_sigma <= 64,
          "clip: noise_sigma must be in [0, 64] grey levels, got " + std::to_string(noise_sigma));
  Require(std::isfinite(yaw_deg) && yaw_deg >= 0 && yaw_deg <= 30,
          "clip: yaw_deg must be in [0, 30], got " + std::to_string(yaw_deg));
  Require(std::isfinite(blink_every_s) && (blink_every_s == 0 || blink_every_s >= 0.5),
          "clip: blink_every_s must be 0 (no blinks) or >= 0.5 s, got " + std::to_string(blink_every_s));
  Require(std::isfinite(talk) && talk >= 0 && talk <= 0.5,
          "clip: talk must be in [0, 0.5] IOD, got " + std::to_string(talk));
  Require(std::isfinite(motion_blur) && motion_blur >= 0 && motion_blur <= 1,
          "clip: motion_blur must be in [0, 1], got " + std::to_string(motion_blur));
  Require(crf >= 0 && crf <= 51, "clip: crf must be in [0, 51], got " + std::to_string(crf));
}

double IntensityAt(const Person& person, const ClipOptions& options, double t_s) {
  const double clip_s = options.frames / options.fps;
  const double speed = std::max(0.1, person.speed);
  const double delay = std::min(person.onset_delay_s, 0.25 * clip_s);
  const double rise = 0.3 * clip_s / speed, hold = 0.2 * clip_s / speed;
  const double fall = 0.3 * clip_s / speed;
  auto smooth = [](double x) {
    x = std::clamp(x, 0.0, 1.0);
    return x * x * (3.0 - 2.0 * x);
  };
  if (t_s <= delay) return 0.0;
  if (t_s < delay + rise) return smooth((t_s - delay) / rise);
  if (!options.relax || t_s < delay + rise + hold) return 1.0;
  return 1.0 - smooth((t_s - delay - rise - hold) / fall);
}

std::string ClipSettingsJson(const Person& person, const ClipOptions& o) {
  nlohmann::json j;
  j["person"] = {{"id", person.id},
                 {"seed", person.seed},
                 {"expression_gain", person.expression_gain},
                 {"onset_delay_s", person.onset_delay_s},
                 {"speed", person.speed},
                 {"iod_px", person.neutral_in_face.InterOcularDistance()}};
  if (!person.photo_bgr.empty()) j["person"]["photo"] = person.photo_name;
  j["expression"] = std::string(ExpressionName(o.expression));
  j["seed"] = o.seed;
  j["width"] = o.width;
  j["height"] = o.height;
  j["frames"] = o.frames;
  j["fps"] = o.fps;
  j["iod_px"] = o.iod_px;
  j["head_motion"] = {{"translation_px", o.head.translation_px},
                      {"rotation_deg", o.head.rotation_deg},
                      {"scale", o.head.scale},
                      {"period_s", o.head.period_s}};
  j["lighting_drift"] = o.lighting_drift;
  j["noise_sigma"] = o.noise_sigma;
  j["relax"] = o.relax;
  j["yaw_deg"] = o.yaw_deg;
  j["blink_every_s"] = o.blink_every_s;
  j["talk"] = o.talk;
  j["motion_blur"] = o.motion_blur;
  j["crf"] = o.crf;
  return j.dump();
}

}  // namespace expcap::samples
