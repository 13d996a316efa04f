#include "expcap/animation/motion_scaling.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "expcap/base/error.h"

namespace expcap::animation {

using landmarks::Part;
using landmarks::Shape;

std::string_view MotionRuleName(MotionRule rule) {
  switch (rule) {
    case MotionRule::kUniform:
      return "uniform";
    case MotionRule::kPartSize:
      return "part-size";
  }
  return "unknown";
}

std::optional<MotionRule> MotionRuleFromName(std::string_view name) {
  for (MotionRule r : {MotionRule::kUniform, MotionRule::kPartSize}) {
    if (MotionRuleName(r) == name) return r;
  }
  return std::nullopt;
}

void MotionScalingOptions::Check() const {
  Require(std::isfinite(gain) && gain >= 0 && gain <= 10,
          "motion scaling options: gain must be in [0, 10], got " + std::to_string(gain));
  Require(std::isfinite(max_ratio) && max_ratio >= 1 && max_ratio <= 20,
          "motion scaling options: max_ratio must be in [1, 20], got " + std::to_string(max_ratio));
}

namespace {

// Point `k` of a part's contour (the order of shared/docs/point-scheme.md, which scheme.h keeps).
const Eigen::Vector2d& At(const Shape& s, Part part, size_t k) {
  return s[landmarks::PartPoints(part)[k]];
}

Eigen::Vector2d PartCentre(const Shape& s, Part part) { return s.MeanOf(landmarks::PartPoints(part)); }

// Eye contour order: for the image-left eye outer corner, upper lid (2), inner corner, lower lid
// (2); the image-right eye starts at its inner corner. Either way positions 0 and 3 are the
// corners, 1-2 the upper lid and 4-5 the lower lid.
PartSize EyeSize(const Shape& s, Part eye) {
  const Eigen::Vector2d upper = 0.5 * (At(s, eye, 1) + At(s, eye, 2));
  const Eigen::Vector2d lower = 0.5 * (At(s, eye, 4) + At(s, eye, 5));
  return {(At(s, eye, 0) - At(s, eye, 3)).norm(), (upper - lower).norm()};
}

PartSize BrowSize(const Shape& s, Part brow, Part eye) {
  const auto pts = landmarks::PartPoints(brow);
  return {(s[pts.front()] - s[pts.back()]).norm(), (PartCentre(s, brow) - PartCentre(s, eye)).norm()};
}

}  // namespace

PartSizes MeasureParts(const Shape& s) {
  Require(s.AllFinite(), "measuring parts: the shape has non-finite points");
  PartSizes out;
  auto set = [&](Part p, PartSize size) { out[static_cast<size_t>(p)] = size; };
  set(Part::kMouth, {(s[landmarks::kMouthCornerLeft] - s[landmarks::kMouthCornerRight]).norm(),
                     (s[landmarks::kUpperLipTop] - s[landmarks::kLowerLipBottom]).norm()});
  set(Part::kEyeLeft, EyeSize(s, Part::kEyeLeft));
  set(Part::kEyeRight, EyeSize(s, Part::kEyeRight));
  set(Part::kBrowLeft, BrowSize(s, Part::kBrowLeft, Part::kEyeLeft));
  set(Part::kBrowRight, BrowSize(s, Part::kBrowRight, Part::kEyeRight));
  // Nose contour: bridge top (0), lower bridge, tip, then the base from one wing (3) over the
  // bottom centre to the other wing (7).
  set(Part::kNose, {(At(s, Part::kNose, 3) - At(s, Part::kNose, 7)).norm(),
                    (At(s, Part::kNose, 0) - s[landmarks::kNoseBottom]).norm()});
  const auto jaw = landmarks::PartPoints(Part::kJaw);
  const Eigen::Vector2d ears = 0.5 * (s[jaw.front()] + s[jaw.back()]);
  set(Part::kJaw, {(s[jaw.front()] - s[jaw.back()]).norm(), (s[landmarks::kChin] - ears).norm()});
  return out;
}

PartScales ComputePartScales(const Shape& reference_in_canonical,
                             const Shape& caricature_in_canonical,
                             const MotionScalingOptions& options) {
  options.Check();
  PartScales out;
  out.factor.fill(Eigen::Vector2d::Constant(options.gain));
  if (options.rule == MotionRule::kUniform) return out;
  const PartSizes ref = MeasureParts(reference_in_canonical);
  const PartSizes car = MeasureParts(caricature_in_canonical);
  const double scale = reference_in_canonical.InterOcularDistance();
  auto ratio = [&](double c, double r, Part p, const char* what) {
    // A part a thousandth of the face across has no size to measure motion against.
    Require(r > 1e-3 * scale, "motion scaling: the reference face's " +
                                  std::string(landmarks::PartName(p)) + " has no " + what);
    return std::clamp(c / r, 1.0 / options.max_ratio, options.max_ratio);
  };
  for (Part p : landmarks::kAllParts) {
    const size_t i = static_cast<size_t>(p);
    out.factor[i] = options.gain * Eigen::Vector2d(ratio(car[i].width, ref[i].width, p, "width"),
                                                   ratio(car[i].height, ref[i].height, p, "height"));
  }
  return out;
}

Shape ScaleDisplacement(const Shape& displacement, const PartScales& scales) {
  Shape out;
  for (const landmarks::PointInfo& info : landmarks::Points()) {
    out[info.index] = displacement[info.index].cwiseProduct(scales.of(info.part));
  }
  return out;
}

}  // namespace expcap::animation
