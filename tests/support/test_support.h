// Helpers shared by the tests: a fresh temporary folder per test, the optional real data, and
// the path of the built expcap program for end-to-end tests.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace expcap::testing {

// A fresh, empty folder under the system temp dir, removed when the object goes out of scope.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// shared/data (EXPCAP_SHARED_DATA), or empty if absent.
std::filesystem::path SharedDataDir();
// Path of the expcap program (EXPCAP_BIN), or empty.
std::filesystem::path ExpcapBinary();

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Runs a shell command line, capturing stdout and stderr.
CommandResult RunCommand(const std::string& command_line);

}  // namespace expcap::testing

// Skips the current test unless shared/data/<sub> exists.
#define EXPCAP_REQUIRE_SHARED_DATA(sub)                                                        \
  do {                                                                                          \
    if (::expcap::testing::SharedDataDir().empty() ||                                           \
        !std::filesystem::exists(::expcap::testing::SharedDataDir() / (sub))) {                 \
      GTEST_SKIP() << "shared data '" << (sub) << "' absent (set EXPCAP_SHARED_DATA); skipped"; \
    }                                                                                           \
  } while (0)
