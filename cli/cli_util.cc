#include "cli_util.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <system_error>

#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/image_io.h"

namespace expcap::cli {

std::string OneLineError(const std::string& message) {
  std::string line;
  size_t start = 0;
  while (start <= message.size()) {
    size_t end = message.find_first_of("\r\n", start);
    if (end == std::string::npos) end = message.size();
    std::string part = message.substr(start, end - start);
    part.erase(0, part.find_first_not_of(" \t"));
    part.erase(part.find_last_not_of(" \t") + 1);
    if (!part.empty()) line += (line.empty() ? "" : "; ") + part;
    start = end + 1;
  }
  if (line.empty()) line = "unknown failure";
  return "expcap: error: " + line + "\n";
}

void PrintJson(const nlohmann::ordered_json& value) {
  std::fputs((value.dump(2) + "\n").c_str(), stdout);
}

nlohmann::ordered_json JsonNumber(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

std::string FormatNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", value);
  return buffer;
}

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string LowerExtension(const std::filesystem::path& path) {
  return Lower(path.extension().string());
}

bool IsImagePath(const std::filesystem::path& p) {
  const std::string ext = LowerExtension(p);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff" || ext == ".webp" || ext == ".pgm" || ext == ".ppm";
}

std::vector<std::filesystem::path> ExpandFolders(
    const std::vector<std::string>& inputs,
    const std::function<bool(const std::filesystem::path&)>& keep, const std::string& kinds) {
  namespace fs = std::filesystem;
  std::vector<fs::path> out;
  for (const auto& input : inputs) {
    std::error_code ec;
    if (!fs::is_directory(input, ec)) {
      out.emplace_back(input);
      continue;
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(input, ec)) {
      if (e.is_regular_file() && keep(e.path())) files.push_back(e.path());
    }
    Require(!ec, "cannot list folder '" + input + "': " + ec.message());
    Require(!files.empty(), "folder '" + input + "' holds no " + kinds);
    std::sort(files.begin(), files.end());
    out.insert(out.end(), files.begin(), files.end());
  }
  return out;
}

void RequireExtension(const std::filesystem::path& path, std::initializer_list<const char*> allowed,
                      const std::string& option, const std::string& expected) {
  const std::string ext = LowerExtension(path);
  const bool ok = std::any_of(allowed.begin(), allowed.end(),
                              [&](const char* a) { return ext == a; });
  Require(ok, option + " " + path.string() + ": expected " + expected);
}

void RequireOutputFolder(const std::filesystem::path& path, const std::string& option) {
  const std::filesystem::path parent = path.parent_path();
  std::error_code ec;
  Require(parent.empty() || std::filesystem::is_directory(parent, ec),
          option + " " + path.string() + ": folder '" + parent.string() + "' does not exist");
  Require(!std::filesystem::is_directory(path, ec),
          option + " " + path.string() + ": is a folder, expected a file name");
}

void RequireNotAnInput(const std::filesystem::path& output, const std::filesystem::path& input,
                       const std::string& option, const std::string& input_what) {
  std::error_code ec;
  const bool same = std::filesystem::exists(output, ec) && std::filesystem::exists(input, ec) &&
                    std::filesystem::equivalent(output, input, ec) && !ec;
  Require(!same, option + " " + output.string() + ": is the " + input_what +
                     " itself; give another output file name (it would be overwritten)");
}

void CreateOutputFolder(const std::filesystem::path& dir, const std::string& option) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  Require(!ec && std::filesystem::is_directory(dir),
          option + ": cannot create folder '" + dir.string() + "'" +
              (ec ? ": " + ec.message() : std::string(": a file of that name exists")));
}

void ParseNeutralOption(const std::string& value, normalize::NeutralOptions* options) {
  if (value == "first") {
    options->rule = normalize::NeutralRule::kFirstFrame;
  } else if (value == "auto") {
    options->rule = normalize::NeutralRule::kAuto;
  } else {
    size_t used = 0;
    long long frame = -1;
    try {
      frame = std::stoll(value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    Require(used == value.size() && frame >= 0,
            "--neutral: expected a frame number, 'first' or 'auto', got '" + value + "'");
    options->rule = normalize::NeutralRule::kFrame;
    options->frame = frame;
  }
}

cv::Mat ReadPhotoOrFirstFrame(const std::string& path, const std::string& option) {
  cv::Mat photo = capture::ReadImage(path, cv::IMREAD_COLOR);
  if (!photo.empty()) return photo;
  try {
    auto source = capture::OpenFrameSource(path);
    capture::Frame frame;
    if (source->Read(&frame)) return frame.bgr;
  } catch (const Error&) {
  }
  throw Error(option + " " + path + ": neither an image OpenCV can read nor a video with a frame");
}

}  // namespace expcap::cli
