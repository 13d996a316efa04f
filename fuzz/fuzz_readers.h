// The readers the fuzz targets drive (one entry a target), shared with the regression test
// (tests/fuzz/): each function feeds one input to one reader the way a user's file reaches it and
// checks what must hold of an accepted input (bit-exact write/read round trips, a stable JSON
// text). A malformed input makes it throw expcap::Error; anything else that goes wrong (another
// exception, an abort on a broken round trip, a sanitizer report) is a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace expcap::fuzz {

using ReadFn = void (*)(const uint8_t* data, size_t size);

struct ReaderTarget {
  std::string_view name;  // fuzz_<name> is the binary, fuzz/regressions/<name>/ its findings
  ReadFn read;
};

// Every fuzz target. A new reader gets an entry here (and one line in fuzz/CMakeLists.txt) in the
// change that adds it.
const std::vector<ReaderTarget>& ReaderTargets();

// The entry named `name`; aborts if there is none.
const ReaderTarget& FindReaderTarget(std::string_view name);

}  // namespace expcap::fuzz
