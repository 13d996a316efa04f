#include "expcap/base/text_file.h"

#include <fstream>
#include <sstream>
#include <system_error>

#include "expcap/base/error.h"

namespace expcap {

std::string ReadFileText(const std::filesystem::path& path, std::string_view what,
                         std::string_view hint) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw Error(path.string() + ": file not found");
  if (std::filesystem::is_directory(path, ec)) {
    throw Error(path.string() + ": is a folder, expected " + std::string(what));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw Error(path.string() + ": cannot open for reading" +
                (hint.empty() ? std::string() : " (" + std::string(hint) + ")"));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(path.string() + ": read error");
  return std::move(ss).str();
}

nlohmann::json ParseJsonText(std::string_view text, std::string_view origin) {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string(origin) + ": not valid JSON: " + e.what());
  }
}

}  // namespace expcap
