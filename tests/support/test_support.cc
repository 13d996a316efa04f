#include "test_support.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>

namespace expcap::testing {

TempDir::TempDir() {
  std::random_device rd;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "test";
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  path_ = std::filesystem::temp_directory_path() /
          ("expcap-" + name + "-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  if (std::getenv("EXPCAP_KEEP_TEST_FILES") == nullptr) std::filesystem::remove_all(path_, ec);
}

std::filesystem::path SharedDataDir() {
  const char* env = std::getenv("EXPCAP_SHARED_DATA");
  if (env == nullptr || *env == '\0') env = EXPCAP_SHARED_DATA_DEFAULT;
  if (*env == '\0') return {};
  std::filesystem::path p(env);
  return std::filesystem::exists(p) ? p : std::filesystem::path{};
}

std::filesystem::path ExpcapBinary() {
  const char* env = std::getenv("EXPCAP_BIN");
  return std::filesystem::path(env != nullptr && *env != '\0' ? env : EXPCAP_BIN_DEFAULT);
}

CommandResult RunCommand(const std::string& command_line) {
  TempDir dir;
  const auto out_path = dir / "stdout";
  const auto err_path = dir / "stderr";
  const std::string full = command_line + " >" + out_path.string() + " 2>" + err_path.string() +
                           " </dev/null";
  CommandResult r;
  const int status = std::system(full.c_str());
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  r.out = slurp(out_path);
  r.err = slurp(err_path);
  // In the sanitizer build (scripts/sanitize.sh) a finding in a program a test runs must fail the
  // test even when the test expected the program to fail.
  if (r.err.find("ERROR: AddressSanitizer") != std::string::npos ||
      r.err.find("ERROR: LeakSanitizer") != std::string::npos ||
      r.err.find(": runtime error: ") != std::string::npos) {
    ADD_FAILURE() << "sanitizer report from: " << command_line << "\n" << r.err;
  }
  return r;
}

}  // namespace expcap::testing
