// The face model of the caricature (paper 2 and 3): a face is its seven parts (each eyebrow, each
// eye, the nose, the mouth, the jaw contour; point sets from landmarks/scheme.h) and their
// arrangement (paper 3.2: the six points centre of each eyebrow, centre of each eye, bottom of
// the nose, centre of the mouth; Shape::ArrangementPoints()).
//
// A part's *shape* is its points relative to the part's own centre (the mean of its points), in
// the normalisation canonical frame (normalize/canonical.h). Its size is NOT normalised away: the
// canonical frame has already removed the size of the whole face (the eye-nose triangle has a
// fixed area), so what is left of a part's size is its size relative to the face -- a big nose, a
// wide mouth -- which is exactly what a caricaturist exaggerates (paper 5.1 speaks of "very large
// and wide mouth" caricatures). Normalising each part's size would make those features
// invisible to the eigenspace.
//
// A part's *anchor* is where the arrangement places it: the arrangement point of the part (the
// centre for the brows, eyes and mouth, whose arrangement points are their centres; point 32 for
// the nose, whose arrangement point is its bottom). The jaw has no arrangement point of its own:
// it follows the arrangement as a whole (see caricature.h).
#pragma once

#include <array>
#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::caricature {

// The parts in file and report order (those of landmarks::kAllParts).
inline constexpr std::array<landmarks::Part, landmarks::kNumParts> kParts = landmarks::kAllParts;

// The arrangement point that anchors `part`, or nullopt for the jaw.
std::optional<landmarks::ArrangementPoint> AnchorOf(landmarks::Part part);

// The part's points as a 2xN matrix (scheme order), relative to their mean (the part centre).
Eigen::Matrix2Xd PartShape(const landmarks::Shape& shape, landmarks::Part part);
// Mean of the part's points.
Eigen::Vector2d PartCentre(const landmarks::Shape& shape, landmarks::Part part);
// The six arrangement points as a 2x6 matrix (column k = landmarks::ArrangementPoint k).
Eigen::Matrix2Xd ArrangementMatrix(const landmarks::Shape& shape);

// Width and height of a part: the extent of its points along x and y of the shape's frame.
Eigen::Vector2d PartExtent(const landmarks::Shape& shape, landmarks::Part part);

}  // namespace expcap::caricature
