// Per-frame error of one point sequence (a track) against another (the reference), normalised by
// the reference's inter-ocular distance (outer eye corners, points 35 and 44; point-scheme.md,
// "NME"). The metric behind `expcap compare`; tracking tests call it directly.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"

namespace expcap::landmarks {

struct CompareOptions {
  // A frame counts as "over threshold" when its NME exceeds this fraction of the IOD.
  double threshold = 0.10;
  void Check() const;  // throws Error unless 0 < threshold < inf
};

// One reference frame that could be evaluated (reference successful).
struct FrameError {
  int64_t frame_index = 0;  // the reference's frame index
  double timestamp_s = 0;   // the reference's timestamp, seconds
  // The track has no successful frame with this index (success=0 or the frame is missing).
  bool track_failed = false;
  bool track_missing = false;  // subset of track_failed: no frame with this index at all
  // Mean point-to-point distance / reference IOD (a fraction, 0.05 = 5 % of IOD); NaN if failed.
  double nme = 0;
  // The same, over each part's points only (index = static_cast<int>(Part)); NaN if failed.
  std::array<double, kNumParts> part_nme{};
};

struct CompareResult {
  std::vector<FrameError> frames;  // every evaluated frame, in the reference's order
  int64_t frames_evaluated = 0;    // reference successful: frames_compared + track_failures
  int64_t frames_compared = 0;     // both successful: these have a finite nme
  int64_t track_failures = 0;      // reference successful, track failed or missing
  int64_t track_missing = 0;       // of track_failures: frame index absent from the track
  int64_t reference_failures = 0;  // reference frames with success=0 (skipped)
  int64_t track_unmatched = 0;     // track frames whose index the reference lacks (ignored)

  // Over the compared frames (NaN when none was compared); fractions of the IOD.
  double mean_nme = 0, median_nme = 0, p95_nme = 0;
  int64_t worst_frame_index = -1;  // frame with the largest nme, -1 if none compared
  double worst_nme = 0;
  std::array<double, kNumParts> part_mean_nme{};
  // (compared frames with nme > threshold + track failures) / frames_evaluated: a failure counts
  // as a frame over threshold.
  double fraction_over_threshold = 0;
  double threshold = 0.10;  // the threshold used
};

// Matches frames by frame index. A sequence of exactly one frame (e.g. a .pts file) stands for
// frame 0, whatever index it carries. Throws Error when no reference frame is successful or
// frame indices of the two do not overlap at all, or when a reference frame's IOD is zero.
CompareResult CompareSequences(const ShapeSequence& track, const ShapeSequence& reference,
                               const CompareOptions& options = {});

// Linear-interpolation percentile (numpy's default) of `values`, q in [0, 100]; NaN if empty.
double Percentile(std::vector<double> values, double q);

}  // namespace expcap::landmarks
