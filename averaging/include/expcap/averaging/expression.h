// An expression: a sequence of per-point displacements from the neutral face in the canonical
// frame (normalize/canonical.h), either the average over people (paper 6.2 steps 2-3) or one
// person's own (paper 6.3), with its spread and provenance.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "expcap/landmarks/shape.h"

namespace expcap::averaging {

// Largest number of frames an average or a retargeted sequence may have (options are checked
// against it): over an hour at 25 fps; larger values are typos that would exhaust memory.
inline constexpr int kMaxAverageFrames = 100000;


enum class ExpressionKind { kAverage, kPersonal };
std::string_view ExpressionKindName(ExpressionKind kind);  // "average", "personal"
std::optional<ExpressionKind> ExpressionKindFromName(std::string_view name);

// One recording that went into an expression.
struct Contributor {
  std::string person;          // person id or name as given by the user ("" if unknown)
  std::string video;           // source video path as recorded in the track
  std::string video_sha256;    // its content hash when known
  std::string track;           // the track file the motion came from
  std::string track_sha256;
  std::string motion;          // the motion file, when read from one
  int64_t first_frame = 0;     // source frame indices of the segment used, inclusive
  int64_t apex_frame = 0;
  int64_t last_frame = 0;
  std::string normalization;   // normalize::MethodName of its motion
  std::string tracker_settings;  // the track's SequenceMetadata::settings_json
  std::string tracker;           // the track's SequenceMetadata::generator
};

struct Expression {
  std::string name;  // "happiness", "surprise", ... (free text; samples::ExpressionName style)
  ExpressionKind kind = ExpressionKind::kAverage;
  // Playback rate of the frames, frames per second: (num_frames - 1) / mean segment duration.
  double fps = 25.0;
  int apex_index = 0;  // frame of the largest mean displacement
  // The (mean) neutral face, canonical frame.
  landmarks::Shape neutral_in_canonical;
  // Per frame: mean displacement of each point from neutral over the contributors (the
  // "average motion vectors" of 6.2 step 3), canonical units. Frame 0 is the segment onset.
  std::vector<landmarks::Shape> mean_displacement;
  // Per frame: standard deviation over contributors of each point's displacement, per axis
  // (x: stddev of dx, y: stddev of dy), canonical units. Zero for a personal expression.
  std::vector<landmarks::Shape> stddev_displacement;
  std::vector<Contributor> contributors;
  std::string alignment;       // "linear", "dtw" or "none": how timings were aligned
  std::string generator;       // e.g. "expcap 0.1.0 library"
  std::string settings_json;   // the averaging options as JSON text

  int num_frames() const { return static_cast<int>(mean_displacement.size()); }
  // neutral + mean displacement of frame k: the average position of each point (6.2 step 2).
  landmarks::Shape MeanShapeInCanonical(int k) const;
  // Throws expcap::Error when sizes disagree, a value is not finite, or there are no frames.
  void Check() const;
};

// The expression file (JSON, versioned, self-describing):
//  {"format":"expcap-expression","version":1,"scheme":"expcap59","units":"canonical",
//   "name":"happiness","kind":"average","fps":25,"apex_index":10,"alignment":"linear",
//   "neutral":[[x,y]*59],"mean_displacement":[[[dx,dy]*59]*frames],
//   "stddev_displacement":[...],"contributors":[{...}],"generator":"...","settings":{...}}
inline constexpr int kExpressionFormatVersion = 1;
inline constexpr std::string_view kExpressionFormat = "expcap-expression";
std::string ExpressionToJsonText(const Expression& expression);
// `origin` names the text's source in error messages.
Expression ExpressionFromJsonText(std::string_view text, std::string_view origin);
void WriteExpressionJson(const Expression& expression, const std::filesystem::path& path);
Expression ReadExpressionJson(const std::filesystem::path& path);

}  // namespace expcap::averaging
