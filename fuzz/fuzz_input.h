// Shared by the libFuzzer targets (fuzz/README.md): the readers take paths, so each input is
// written to a file of the right name in a private folder in RAM (/dev/shm when present), and the
// reader runs on it. The only outcome allowed besides success is a one-line expcap::Error: any
// other exception escapes (libFuzzer reports the abort as a crash), a multi-line message aborts,
// and ASan/UBSan report memory errors and undefined behaviour.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace expcap::fuzz {

// This process's scratch folder (created on first use, removed at exit).
const std::filesystem::path& ScratchDir();

// Writes `data` to ScratchDir()/name (replacing the previous input) and returns the path.
std::filesystem::path WriteInput(const uint8_t* data, size_t size, const std::string& name);

// Splits an input into files at lines equal to kFileSeparator (the multi-file inputs of the library
// CSV folder); missing trailing parts are absent files.
inline constexpr std::string_view kFileSeparator = "--expcap-fuzz-next-file--";
std::vector<std::string> SplitFiles(const uint8_t* data, size_t size);

// Aborts unless `message` is one non-empty line (what the CLI prints after "expcap: error: ").
void CheckOneLine(const std::string& message);

// Runs `read`; an expcap::Error must carry a one-line message, anything else propagates.
template <class F>
void ExpectResultOrError(F&& read);

}  // namespace expcap::fuzz

#include "expcap/base/error.h"

template <class F>
void expcap::fuzz::ExpectResultOrError(F&& read) {
  try {
    read();
  } catch (const expcap::Error& e) {
    CheckOneLine(e.what());
  }
}
