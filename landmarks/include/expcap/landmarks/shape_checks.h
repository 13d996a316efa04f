// Pure plane geometry on the part contours of a 59-point shape: segment crossings, contour
// self-crossings, crossings between parts, point in polygon. Used by the tracker (a sanity check
// on every tracked frame) and by caricature/constraints.h (the merge constraints of paper 3.3 and
// 5.1). Everything here is invariant to similarity transforms (including reflections) of the
// shape, so it works in any frame: image pixels, the canonical frame, y up or y down.
//
// A part's contour is its points in scheme order (landmarks::PartPoints), closed (last point joined
// to the first) for the eyes and the mouth (landmarks::PartIsClosed), open for the brows, the jaw
// and the nose -- the same polylines viz draws.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::landmarks {

// Whether the closed segments [a0, a1] and [b0, b1] share a point (a proper crossing, a touch at
// an end point or a collinear overlap). Exact orientation predicates on doubles, no tolerance.
bool SegmentsCross(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                   const Eigen::Vector2d& b1);

// Even-odd rule: whether `p` is strictly inside the closed polygon (vertices in order; the last
// joined to the first). Points exactly on the boundary may go either way.
bool PointInPolygon(const Eigen::Vector2d& p, std::span<const Eigen::Vector2d> polygon);

// Distance from `p` to the segment [a, b] (to `a` when a == b).
double DistanceToSegment(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b);

// One crossing of two contour segments. A segment is named by its two end points (expcap
// indices, a0 -> a1 in contour order). For a self-crossing part_a == part_b.
struct ContourCrossing {
  Part part_a = Part::kJaw;
  int a0 = 0, a1 = 0;
  Part part_b = Part::kJaw;
  int b0 = 0, b1 = 0;
  bool self() const { return part_a == part_b; }
};

// Every crossing of non-adjacent segments of one part's contour (segments sharing a contour
// point are adjacent and not tested), and every crossing between segments of two different
// parts. Empty for a sound shape; points that are not finite are skipped with their segments
// (check Shape::AllFinite separately). A few microseconds (about 1500 segment pairs, with a
// bounding-box test per pair of parts first).
//
// tolerance_iod (IOD units, >= 0): a crossing counts only when it is deeper than this, its depth
// being the shortest distance from an end point of either segment to the other segment, i.e.
// about how far one point must move to undo it (CrossingDepth). 0 counts every crossing and
// touch (exact; the caricature constraints). The tracker uses a small tolerance: on a small face
// (IOD 50 px) a cupid's-bow point a few tenths of a pixel across its neighbour's segment is
// matching noise, not a fold; a folded eye or mouth is a crossing of a large part of the IOD.
std::vector<ContourCrossing> FindContourCrossings(const Shape& shape, double tolerance_iod = 0.0);
// The self-crossings of one part only / the crossings between two parts only.
std::vector<ContourCrossing> FindSelfCrossings(const Shape& shape, Part part,
                                               double tolerance_iod = 0.0);
std::vector<ContourCrossing> FindCrossingsBetween(const Shape& shape, Part a, Part b,
                                                  double tolerance_iod = 0.0);
// Depth of a crossing of [a0, a1] and [b0, b1] (same units as the points): the smallest distance
// from one segment's end point to the other segment. 0 for a touch.
double CrossingDepth(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1,
                     const Eigen::Vector2d& b0, const Eigen::Vector2d& b1);

}  // namespace expcap::landmarks
