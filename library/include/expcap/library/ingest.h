// Turning input files into library entries and entries into averages (paper 6.2 steps 1-3): a
// track (image pixels) is normalised by expcap::normalize on the way in; a motion file is taken
// as normalised already. Only the chosen segment's frames are stored.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "expcap/averaging/align.h"
#include "expcap/averaging/average.h"
#include "expcap/base/progress.h"
#include "expcap/library/library.h"
#include "expcap/normalize/motion.h"

namespace expcap::library {

struct IngestOptions {
  std::string expression;  // required: "happiness", ...
  std::string person;      // required: person id
  // Source frame indices A..B (FrameRecord::frame_index, inclusive) of the expression; unset:
  // every frame of the file.
  std::optional<std::pair<int64_t, int64_t>> frames;
  // The recorded video the file's points came from, when the file does not say (a track CSV
  // carries no metadata): path, frames per second and size (0 if unknown). Its SHA-256 is
  // computed. Overrides what the file states.
  struct Recording {
    std::filesystem::path path;
    double fps = 0.0;
    int width = 0, height = 0;
  };
  std::optional<Recording> video;
  // Normalisation and neutral choice for a track. A motion file has its neutral already: giving
  // a neutral rule other than kFirstFrame for one is an error.
  normalize::MotionOptions motion = DefaultMotionOptions();
  static normalize::MotionOptions DefaultMotionOptions();  // interpolates gaps up to 0.5 s
  void Check() const;  // throws expcap::Error naming the bad field
};

// Reads `path` (a motion JSON "expcap-motion", or a track: .json, .csv, .pts) and makes the
// entry for options.frames of it. A track of two frames (neutral and apex) is enough. Throws
// expcap::Error naming the file for unreadable input, a range outside the file or with fewer
// than two tracked frames, or a face that cannot be normalised.
Entry EntryFromFile(const std::filesystem::path& path, const IngestOptions& options,
                    ProgressFn progress = {});

// The entry for `segment` of `motion`. input/input_kind/input_sha256 name the file it came from.
Entry EntryFromMotion(const normalize::Motion& motion, const normalize::Segment& segment,
                      const IngestOptions& options, const std::string& input,
                      const std::string& input_sha256, const std::string& input_kind);

// An entry as the averaging module's sample (a motion holding only the entry's frames).
averaging::ExpressionSample SampleOf(const Entry& entry);

// Builds the average of every entry of `expression` in `library` (averaging::AverageExpression)
// and stores it, replacing an earlier one. Throws expcap::Error when there is no such entry.
StoredAverage BuildAverage(Library& library, const std::string& expression,
                           const averaging::AverageOptions& options, ProgressFn progress = {});

}  // namespace expcap::library
