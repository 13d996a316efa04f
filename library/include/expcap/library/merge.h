// Merging expression libraries, e.g. the per-shard libraries of a batch spread over machines
// (`expcap batch --shard I/N`): `expcap library merge A.sqlite B.sqlite ... --into LIB.sqlite`.
//
// An entry is identified by what it was made from: person, expression, the recording's content
// hash (the input file's when the video is unknown), the segment's source frames, and the settings
// (tracker settings, normalisation, neutral rule). An entry whose identity the target already
// holds with the same values (frames, timestamps, neutral face, displacements, apex) is the same
// recording added twice and is kept once. The same identity with different values is a conflict:
// reported, the target's entry kept, the other not added. Averages: one of a name the target lacks
// is added (contributors pointing at the merged entries); one of a name it holds is kept once when
// equal and is a conflict otherwise. Each input is merged in one transaction.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace expcap::library {

struct MergeConflict {
  std::filesystem::path input;
  std::string what;  // "entry 3 (person p01, happiness, ...): differs from entry 7 in ..."
};

struct MergeReport {
  int entries_added = 0;
  int entries_duplicate = 0;  // already held with the same values: kept once
  int averages_added = 0;
  int averages_duplicate = 0;
  std::vector<MergeConflict> conflicts;
};

// Merges `inputs` in order into `into` (created when missing). Throws expcap::Error when an input
// is not an expcap library, is missing, or is `into` itself (by any path).
MergeReport MergeLibraries(const std::vector<std::filesystem::path>& inputs,
                           const std::filesystem::path& into);

}  // namespace expcap::library
