// Reading the faces a command is given (eigenspace build, shape-model build, caricature): points
// files (.pts), landmarks CSV (image,success,...: every successful row), track CSV / shapes JSON
// (one chosen frame), folders (their .pts files and images, in name order) and images (the
// automatic landmarker, tracking/face_detector.h). Every face comes back in its own image pixels.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "expcap/base/progress.h"
#include "expcap/landmarks/shape.h"
#include "expcap/tracking/face_detector.h"

namespace expcap::cli {

struct FaceInput {
  std::string name;                  // file (and row/frame) it came from, for messages and names
  std::filesystem::path source;      // the file itself
  std::optional<std::filesystem::path> image;  // the photograph when known (images, CSV rows)
  landmarks::Shape shape_in_image;   // 59 finite points (NaN when !success)
  bool success = true;               // false: a row/image without a face (keep_failures only)
  std::string label;                 // short name: the file stem or the CSV row's image stem
  // What a landmarks CSV written for this face puts in its image column: the input CSV row's own
  // image field (as written there, not resolved), otherwise the file given.
  std::string image_column;
};

struct FaceInputOptions {
  // Frame of a track file to take (its frame index); nullopt = the first successful frame.
  std::optional<int64_t> frame;
  // Rows of a landmarks CSV with success=0 and images without a face are skipped (counted) when
  // true; otherwise they are an error naming them.
  bool skip_failures = true;
  // Return rows/images without a face as entries with success = false (so that a batch output
  // has one row per input row) instead of dropping them; implies skip_failures.
  bool keep_failures = false;
  tracking::FaceDetectorOptions detector;
};

struct FaceInputs {
  std::vector<FaceInput> faces;
  int skipped = 0;  // rows/images without a face
};

// Throws expcap::Error (one line, naming the file) for unreadable or malformed inputs.
FaceInputs ReadFaceInputs(const std::vector<std::string>& inputs, const FaceInputOptions& options,
                          const ProgressFn& progress = {});

}  // namespace expcap::cli
