// Averaging the normalised motion of several people into one expression (paper 6.2 steps 2-3),
// and keeping one person's own motion as a personal expression (paper 6.3).
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "expcap/averaging/align.h"
#include "expcap/averaging/expression.h"
#include "expcap/base/progress.h"
#include "expcap/normalize/motion.h"
#include "expcap/normalize/segments.h"

namespace expcap::averaging {

enum class TimeAlignment {
  kNone,    // frame k of every segment is frame onset + k (same time since onset); segments
            // shorter than num_frames hold their last frame. Kept to show why alignment matters.
  kLinear,  // every segment resampled linearly onto num_frames frames from onset to offset
  kDtw,     // linear first, then DTW barycentre averaging onto a common reference
};
std::string_view TimeAlignmentName(TimeAlignment a);  // "none", "linear", "dtw"
std::optional<TimeAlignment> TimeAlignmentFromName(std::string_view name);

struct AverageOptions {
  TimeAlignment alignment = TimeAlignment::kLinear;
  // Frames of the resulting expression (the paper's figures show 21); at least 2.
  int num_frames = 21;
  int dba_iterations = 10;  // kDtw only
  double dtw_band = 0.25;   // kDtw: Sakoe-Chiba band, fraction of num_frames (0 < band <= 1)
  void Check() const;
};

// One person's recording of the expression: its motion and the segment of it to use.
struct ExpressionSample {
  normalize::Motion motion;
  normalize::Segment segment;
  std::string person;       // id or name, for provenance
  std::string motion_file;  // path the motion came from, if any
};

// The displacements of a segment's frames, with invalid frames filled by linear interpolation
// between valid neighbours (held at the ends). Throws expcap::Error if the segment lies outside
// the motion or has no valid frame.
ShapeTrack SegmentDisplacements(const normalize::Motion& motion, const normalize::Segment& seg);

// Average of the samples, aligned by options.alignment: per frame and point the mean and the
// standard deviation of the displacement; the neutral is the mean of the people's canonical
// neutral faces. Throws expcap::Error for no samples or bad options.
Expression AverageExpression(std::span<const ExpressionSample> samples, std::string_view name,
                             const AverageOptions& options, ProgressFn progress = {});

// One person's own expression (6.3): their segment resampled linearly onto options.num_frames
// (alignment kNone keeps the frames as they are), spread zero.
Expression PersonalExpression(const ExpressionSample& sample, std::string_view name,
                              const AverageOptions& options);

// Provenance record of a sample (the track's metadata, frame range, method).
Contributor ContributorOf(const ExpressionSample& sample);

}  // namespace expcap::averaging
