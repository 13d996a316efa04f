// Normalised motion of one recording (paper 6.2 step 1, then the "motion of each of 59 feature
// points" of 6.2 step 3): for every frame, the displacement of each point from the person's
// neutral face, in the canonical frame (canonical.h), with the transform that produced it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "expcap/base/progress.h"
#include "expcap/landmarks/shape.h"
#include "expcap/normalize/canonical.h"

namespace expcap::normalize {

enum class NeutralRule {
  kFirstFrame,  // the first successfully tracked frame
  kFrame,       // a frame the user chose (source frame index)
  kAuto,        // the calmest stretch of the recording (FindNeutralFrame)
};
std::string_view NeutralRuleName(NeutralRule rule);  // "first", "frame", "auto"
std::optional<NeutralRule> NeutralRuleFromName(std::string_view name);

struct NeutralOptions {
  NeutralRule rule = NeutralRule::kFirstFrame;
  int64_t frame = 0;  // kFrame: the source frame index (FrameRecord::frame_index)
  // kAuto: length of the sliding window whose motion energy is measured, seconds (converted
  // with the track's fps, 25 if unknown).
  double window_s = 0.5;
  // kAuto: windows whose energy is within this factor of the calmest are "calm"; among them the
  // one whose mean shape is closest to the median shape of the recording wins, so that a held
  // apex (also calm) is not mistaken for the neutral face when the person is mostly neutral.
  double calm_tolerance = 2.0;
  void Check() const;
};

struct MotionOptions {
  NormalizeOptions normalize;
  NeutralOptions neutral;
  // Frames with success=0 stay invalid unless this is set; then gaps of at most
  // max_gap_s between valid frames are filled by linear interpolation of the displacement
  // (and marked interpolated). Gaps at the ends or longer ones stay invalid.
  bool interpolate_invalid = false;
  double max_gap_s = 0.5;
  void Check() const;
};

struct MotionFrame {
  int64_t frame_index = 0;   // index of the frame in the source video
  double timestamp_s = 0.0;  // seconds, from the source track
  bool valid = false;        // tracked (or interpolated) frame with a displacement
  bool interpolated = false; // valid only because MotionOptions::interpolate_invalid filled it
  // Displacement of each point from the neutral face, canonical units; NaN when !valid.
  landmarks::Shape displacement;
  // Maps this frame's image pixels into the canonical frame; NaN when the frame was not tracked.
  landmarks::Affine2d canonical_from_image = landmarks::Affine2d::Constant(
      std::numeric_limits<double>::quiet_NaN());
};

struct Motion {
  Method method = Method::kTriangle;
  NormalizeOptions normalize_options;
  NeutralRule neutral_rule = NeutralRule::kFirstFrame;
  int neutral_index = 0;  // index into `frames` of the neutral frame
  // The neutral face in the canonical frame; a frame's shape is neutral + displacement.
  landmarks::Shape neutral_in_canonical;
  std::vector<MotionFrame> frames;
  // Provenance: the track file it came from (path as given, SHA-256 of its bytes when read from a
  // file) and that track's own metadata (video, video hash, fps, size, tracker settings).
  std::string source_track;
  std::string source_track_sha256;
  landmarks::SequenceMetadata source;
  std::string generator;  // e.g. "expcap 0.1.0 normalize"

  int num_frames() const { return static_cast<int>(frames.size()); }
  // Frames per second: the source's, or estimated from the timestamps, or 25 if neither exists.
  double fps() const;
  // neutral_in_canonical + displacement of frame k (NaN when invalid).
  landmarks::Shape ShapeInCanonical(int k) const;
};

// Normalises a track (image coordinates) into motion. Throws expcap::Error if the sequence is
// not in image coordinates, has no successful frame, the chosen neutral frame does not exist or
// was not tracked, a successful frame has non-finite points, or a face cannot be normalised.
Motion ComputeMotion(const landmarks::ShapeSequence& track_in_image, const MotionOptions& options,
                     ProgressFn progress = {});

// The frame (index into track.frames) chosen as neutral by options.rule. Throws expcap::Error as
// ComputeMotion does.
int FindNeutralFrame(const landmarks::ShapeSequence& track_in_image,
                     const NeutralOptions& options);

// Fills gaps of invalid frames of at most max_gap_frames by linear interpolation of the
// displacement between the valid frames around them; marks them valid and interpolated.
void InterpolateGaps(Motion& motion, int max_gap_frames);

// The motion file (JSON, versioned, self-describing):
//  {"format":"expcap-motion","version":1,"scheme":"expcap59","units":"canonical",
//   "canonical_frame":{"origin":"centroid of points 35,44,32","x_axis":"35->44",
//                      "y_axis":"down","triangle_area":0.3},
//   "method":"triangle","normalize_options":{...},"neutral":{"rule":"first","index":0,
//   "frame":0,"shape":[[x,y]*59]},
//   "source":{"track":"...","track_sha256":"...","metadata":{...}},"generator":"...",
//   "frames":[{"frame":0,"timestamp":0.0,"valid":true,"interpolated":false,
//              "displacement":[[dx,dy]*59] or null,"canonical_from_image":[[a,b,c],[d,e,f]] or null}]}
inline constexpr int kMotionFormatVersion = 1;
inline constexpr std::string_view kMotionFormat = "expcap-motion";
std::string MotionToJsonText(const Motion& motion);
// `origin` names the text's source in error messages (a path, "database row 3").
Motion MotionFromJsonText(std::string_view text, std::string_view origin);
void WriteMotionJson(const Motion& motion, const std::filesystem::path& path);  // atomic
Motion ReadMotionJson(const std::filesystem::path& path);

}  // namespace expcap::normalize
