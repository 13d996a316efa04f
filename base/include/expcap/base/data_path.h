// Where expcap finds the data files it ships (models/: the shape model, the default eigenspace).
#pragma once

#include <filesystem>
#include <string_view>
#include <vector>

namespace expcap {

// The folders searched, in order: $EXPCAP_DATA_DIR (when set and not empty), the install
// prefix's share/expcap/ (compiled in), the source tree's models/ (compiled in, so a build
// folder works without installing).
std::vector<std::filesystem::path> DataSearchPath();

// The first existing `<folder>/<relative>` over DataSearchPath(). Throws expcap::Error naming
// every folder it looked in when none has it (and how to point expcap at another one).
std::filesystem::path FindDataFile(std::string_view relative);

}  // namespace expcap
