#include "expcap/base/data_path.h"

#include <cstdlib>
#include <string>
#include <system_error>

#include "expcap/base/error.h"

#ifndef EXPCAP_INSTALL_DATA_DIR
#error "EXPCAP_INSTALL_DATA_DIR must be defined by the build (base/CMakeLists.txt)"
#endif
#ifndef EXPCAP_SOURCE_MODELS_DIR
#error "EXPCAP_SOURCE_MODELS_DIR must be defined by the build (base/CMakeLists.txt)"
#endif

namespace expcap {

std::vector<std::filesystem::path> DataSearchPath() {
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("EXPCAP_DATA_DIR"); env != nullptr && *env != '\0') {
    dirs.emplace_back(env);
  }
  dirs.emplace_back(EXPCAP_INSTALL_DATA_DIR);
  dirs.emplace_back(EXPCAP_SOURCE_MODELS_DIR);
  return dirs;
}

std::filesystem::path FindDataFile(std::string_view relative) {
  Require(!relative.empty(), "FindDataFile: empty file name");
  std::string looked;
  for (const auto& dir : DataSearchPath()) {
    const std::filesystem::path candidate = dir / std::filesystem::path(relative);
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) return candidate;
    if (!looked.empty()) looked += ", ";
    looked += dir.string();
  }
  throw Error("data file '" + std::string(relative) + "' not found in " + looked +
              " (set EXPCAP_DATA_DIR to the folder that has it)");
}

}  // namespace expcap
