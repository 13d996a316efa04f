#include "fuzz_input.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <system_error>

namespace expcap::fuzz {
namespace {

std::filesystem::path MakeScratchDir() {
  std::error_code ec;
  std::filesystem::path root =
      std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm" : std::filesystem::temp_directory_path();
  std::filesystem::path dir = root / ("expcap-fuzz-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

struct Scratch {
  std::filesystem::path dir = MakeScratchDir();
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

}  // namespace

const std::filesystem::path& ScratchDir() {
  static Scratch scratch;
  return scratch.dir;
}

std::filesystem::path WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  const std::filesystem::path path = ScratchDir() / name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
  return path;
}

std::vector<std::string> SplitFiles(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  size_t start = 0;
  for (;;) {
    // A separator is a whole line: at the start or after '\n', followed by '\n' or the end.
    size_t at = text.find(kFileSeparator, start);
    while (at != std::string_view::npos) {
      const bool line_start = at == 0 || text[at - 1] == '\n';
      const size_t after = at + kFileSeparator.size();
      const bool line_end = after == text.size() || text[after] == '\n';
      if (line_start && line_end) break;
      at = text.find(kFileSeparator, at + 1);
    }
    if (at == std::string_view::npos) {
      parts.emplace_back(text.substr(start));
      return parts;
    }
    parts.emplace_back(text.substr(start, at - start));
    start = std::min(text.size(), at + kFileSeparator.size() + 1);
  }
}

void CheckOneLine(const std::string& message) {
  if (message.empty() || message.find('\n') != std::string::npos ||
      message.find('\r') != std::string::npos) {
    std::fprintf(stderr, "expcap::Error is not one line: [%s]\n", message.c_str());
    std::abort();
  }
}

}  // namespace expcap::fuzz
