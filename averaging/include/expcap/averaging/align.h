// Time alignment of expression segments of people who express at different speeds (paper 6.2
// step 2: frames "at the same timing along the time axis"). A segment is a sequence of
// displacement shapes (canonical frame), all finite.
#pragma once

#include <span>
#include <utility>
#include <vector>

#include "expcap/landmarks/shape.h"

namespace expcap::averaging {

using ShapeTrack = std::vector<landmarks::Shape>;

// Linear resampling onto `num_frames` frames spanning the same interval (first and last frames
// kept). Requires at least 1 input frame and num_frames >= 2 (or 1: the first frame).
ShapeTrack ResampleLinear(std::span<const landmarks::Shape> track, int num_frames);

// Dynamic time warping: the optimal monotone alignment path between a and b under the squared
// Euclidean distance of all 59 points, within a Sakoe-Chiba band of `band` (fraction of the
// longer length, 1 = unconstrained). Pairs (i into a, j into b), from (0,0) to the ends.
std::vector<std::pair<int, int>> DtwPath(std::span<const landmarks::Shape> a,
                                         std::span<const landmarks::Shape> b, double band = 1.0);

struct DbaResult {
  ShapeTrack average;  // the barycentre, reference length
  // For every input track, each reference frame's aligned displacement (the mean of the input
  // frames DTW assigned to it): same length as `average`.
  std::vector<ShapeTrack> aligned;
};

// DTW barycentre averaging (Petitjean et al. 2011): starts from `initial` (e.g. the mean of the
// linearly resampled tracks), then alternates DTW of every track onto the current average and
// the per-frame mean of the assigned frames, for `iterations` rounds or until it no longer moves.
// The DTW paths are computed on each track scaled to unit peak magnitude (so a person's
// expression strength does not distort the timing); the means use the real displacements, each
// person weighing the same.
DbaResult DtwBarycenterAverage(std::span<const ShapeTrack> tracks, const ShapeTrack& initial,
                               int iterations, double band);

}  // namespace expcap::averaging
