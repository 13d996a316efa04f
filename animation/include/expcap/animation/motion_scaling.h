// Motion that matches the exaggeration (paper 6.3: "since the shape and arrangement of facial
// parts are exaggerated in facial caricature, motion parameters are also exaggerated according to
// the intensities of exaggeration for shapes and arrangement").
//
// The rule (kPartSize): a displacement of a point of part p, in the canonical frame
// (normalize/canonical.h), is read as a fraction of that part's own size in the face the
// caricature was made from (the reference), and played back as the same fraction of the
// caricature's part size:
//
//     d'_x = gain * d_x * W_p(caricature) / W_p(reference)
//     d'_y = gain * d_y * H_p(caricature) / H_p(reference)
//
// with W_p, H_p the part's width and height (PartSizes below), each face measured in its own
// canonical frame. A mouth exaggerated to 1.4 times its width smiles 1.4 times wider; an eye
// exaggerated to 0.7 times its height blinks 0.7 times as far. On a real face (the caricature is
// the reference itself, or an unexaggerated caricature) every ratio is 1 and the motion is what
// `expcap retarget` applies: the real-face behaviour is unchanged by construction (issue 9:
// people's smiles differ more than their face shapes predict, so the rule is not applied between
// different real people).
#pragma once

#include <array>
#include <optional>
#include <string_view>

#include <Eigen/Core>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::animation {

enum class MotionRule {
  kUniform,   // every displacement times gain (what `expcap retarget` does)
  kPartSize,  // per part and axis, times the caricature/reference size ratio (above)
};
std::string_view MotionRuleName(MotionRule rule);  // "uniform", "part-size"
std::optional<MotionRule> MotionRuleFromName(std::string_view name);

// The size of one part, in the units of the shape it was measured on. Chosen so that each is a
// distance the part's motion is naturally proportional to, and stays well away from zero on any
// face (the thin brow's own height would not):
//   mouth: width |p47 - p53| (corners), height |p50 - p56| (outer lip top to bottom);
//   eyes:  width corner to corner, height from the upper lid (mean of its two points) to the
//          lower lid (mean of its two points);
//   brows: width end to end, height from the brow's centre to its eye's centre (a raised brow
//          moves in proportion to that gap);
//   nose:  width wing to wing |p30 - p34|, height bridge top to bottom |p27 - p32|;
//   jaw:   width |p0 - p16|, height from the chin p8 to the midpoint of p0 and p16.
struct PartSize {
  double width = 0.0;
  double height = 0.0;
};
using PartSizes = std::array<PartSize, landmarks::kNumParts>;  // indexed by landmarks::Part
// Throws expcap::Error if a point it needs is not finite.
PartSizes MeasureParts(const landmarks::Shape& shape);

struct MotionScalingOptions {
  MotionRule rule = MotionRule::kPartSize;
  // Gain on every displacement after the part scaling (1: as recorded; > 1 exaggerates the
  // expression itself, independently of the caricature). Range [0, 10].
  double gain = 1.0;
  // Each size ratio is clamped into [1 / max_ratio, max_ratio]: a part squashed almost flat by
  // an extreme caricature must not make its motion vanish or explode. Range [1, 20].
  double max_ratio = 4.0;
  void Check() const;  // throws expcap::Error naming the bad field
};

// Per part: the factor on the canonical x and y components of its points' displacements (gain
// included).
struct PartScales {
  std::array<Eigen::Vector2d, landmarks::kNumParts> factor;
  const Eigen::Vector2d& of(landmarks::Part part) const {
    return factor[static_cast<size_t>(part)];
  }
};

// The factors for a caricature whose reference is `reference_in_canonical` (the face it was made
// from), both in their own canonical frames (any common similarity frame works for the ratios,
// as lengths are compared face by face). kUniform: gain everywhere. Throws expcap::Error on bad
// options, non-finite points or a part of zero size in the reference.
PartScales ComputePartScales(const landmarks::Shape& reference_in_canonical,
                             const landmarks::Shape& caricature_in_canonical,
                             const MotionScalingOptions& options);

// The displacement with each point's x and y multiplied by its part's factors.
landmarks::Shape ScaleDisplacement(const landmarks::Shape& displacement, const PartScales& scales);

}  // namespace expcap::animation
