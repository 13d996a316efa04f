// The caricature options that `expcap caricature` and `expcap speak` share: registered once, parsed
// into caricature::CaricatureOptions once (paper 3), so both commands make the same caricature of a
// face from the same flags. Also the single face a command is given (speak), read like
// `caricature` reads one (face_inputs.h).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "face_inputs.h"

namespace expcap::cli {

struct CaricatureFlags {
  std::string space;               // --space; empty: the shipped eigenspace
  std::vector<std::string> parts;  // --part NAME=K
  std::string rule = "sigma";      // --rule
  bool no_adjust = false;          // --no-adjust
  caricature::CaricatureOptions options;  // --shape, --arrangement, --threshold, --full, ...
};

// Adds --space, --shape, --arrangement, --part, --rule, --threshold, --full,
// --zero-below-threshold and --no-adjust to `cmd`, writing into `flags` (which must outlive it).
void AddCaricatureFlags(CLI::App* cmd, CaricatureFlags* flags);

// The options the flags ask for (parts and rule parsed, Check()ed); throws expcap::Error naming
// the bad flag.
caricature::CaricatureOptions ResolveCaricatureOptions(const CaricatureFlags& flags);

// The eigenspace of --space (loaded into *storage), or the shipped one. Throws expcap::Error (one
// line, naming the file) for a file that cannot be read.
const caricature::Eigenspace& ResolveEigenspace(const CaricatureFlags& flags, caricature::Eigenspace* storage);

// The one face of `input` (a .pts, an image, a track CSV/JSON at `frame` or its first successful
// frame, a landmarks CSV of one row). Throws unless there is exactly one face.
FaceInput ReadOneFace(const std::string& input, std::optional<int64_t> frame);

}  // namespace expcap::cli
