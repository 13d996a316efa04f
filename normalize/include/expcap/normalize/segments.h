// Expression segments of a motion: onset, apex and offset frames, given by the user or found
// from the motion magnitude over time, so a long recording with several expressions splits into
// one segment per expression (input to the averaging of paper 6.2 step 2).
#pragma once

#include <vector>

#include "expcap/normalize/motion.h"

namespace expcap::normalize {

struct Segment {
  int onset = 0;   // first frame (index into Motion::frames)
  int apex = 0;    // frame of largest smoothed magnitude in [onset, offset]
  int offset = 0;  // last frame, inclusive
  double peak_magnitude = 0.0;  // smoothed magnitude at the apex, canonical units
  int num_frames() const { return offset - onset + 1; }
};

struct SegmentOptions {
  // Gaussian smoothing of the displacements over time before their magnitude is taken,
  // standard deviation in seconds (0: none).
  double smoothing_s = 0.08;
  // Hysteresis thresholds relative to the noise floor: a segment is a run of frames above
  // floor + low_factor * noise that rises to floor + max(high_factor * noise, min_peak)
  // somewhere. `floor` is a low percentile of the smoothed magnitude (the calm level, raised by
  // tracking noise), `noise` the estimated standard deviation of the smoothed magnitude.
  double low_factor = 3.0;
  double high_factor = 8.0;
  // The rise above the floor must be at least this, canonical units (RMS over the 59 points;
  // a full smile, which moves mostly the 12 mouth points, is about 0.035), so tracking jitter
  // of a neutral recording does not become segments.
  double min_peak = 0.01;
  // The onset and offset are where the magnitude falls to this fraction of the segment's own
  // rise above the floor (or to the low threshold when that is higher), so people with stronger
  // or weaker expressions are cut at the same phase.
  double low_fraction_of_peak = 0.05;
  double min_duration_s = 0.2;  // shorter runs are dropped
  double merge_gap_s = 0.15;    // runs separated by less are merged
  void Check() const;
};

// Per-frame motion magnitude: root mean square over the 59 points of |displacement|, canonical
// units; NaN for invalid frames.
std::vector<double> MotionMagnitude(const Motion& motion);
// The same, with gaps filled linearly and smoothed by options.smoothing_s.
std::vector<double> SmoothedMagnitude(const Motion& motion, const SegmentOptions& options);

// Segments found automatically, in time order. Empty when the recording never moves beyond the
// thresholds. Throws expcap::Error on bad options or a motion without valid frames.
std::vector<Segment> FindSegments(const Motion& motion, const SegmentOptions& options);

// A user-given segment: frames [first, last] (indices into Motion::frames, inclusive); the apex
// is found inside. Throws expcap::Error when the range is empty, out of bounds or has fewer than
// two valid frames.
Segment SegmentFromRange(const Motion& motion, int first, int last,
                         const SegmentOptions& options = {});

}  // namespace expcap::normalize
