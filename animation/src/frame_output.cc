#include "expcap/animation/frame_output.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>
#include <system_error>
#include <vector>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_io.h"
#include "expcap/capture/video_writer.h"

namespace expcap::animation {

namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool EndsWithSeparator(const std::filesystem::path& p) {
  const std::string s = p.string();
  return !s.empty() && (s.back() == '/' || s.back() == std::filesystem::path::preferred_separator);
}

// Index of a "frame_NNNNN.png" name, or -1.
int FrameIndexOf(const std::string& name) {
  int number = 0;
  char tail[8] = {};
  if (name.size() != FrameFileName(0).size() ||
      std::sscanf(name.c_str(), "frame_%5d.%3s", &number, tail) != 2 || std::string(tail) != "png") {
    return -1;
  }
  return number - 1;
}

}  // namespace

std::string FrameFileName(int k) {
  char name[32];
  std::snprintf(name, sizeof(name), "frame_%05d.png", k + 1);
  return name;
}

FrameOutputKind FrameOutputKindOf(const std::filesystem::path& path) {
  std::error_code ec;
  if (EndsWithSeparator(path) || std::filesystem::is_directory(path, ec)) {
    return FrameOutputKind::kFolder;
  }
  const std::string ext = Lower(path.extension().string());
  for (const char* video : {".mp4", ".mkv", ".avi", ".mov", ".gif"}) {
    if (ext == video) return FrameOutputKind::kVideo;
  }
  throw Error(path.string() + ": an animation goes to a video (.mp4, .gif, .mkv, .avi, .mov) or a "
              "folder (end the name with '/')");
}

void WriteFrames(const FrameRenderer& render, int count, double fps,
                 const std::filesystem::path& path, ProgressFn progress) {
  Require(count >= 1, "writing frames to " + path.string() + ": no frame to write");
  Require(std::isfinite(fps) && fps > 0, "writing frames to " + path.string() + ": fps must be > 0");
  if (FrameOutputKindOf(path) == FrameOutputKind::kVideo) {
    capture::VideoWriterOptions o;
    o.fps = fps;
    auto writer = capture::VideoWriter::Open(path, 0, 0, o);
    for (int k = 0; k < count; ++k) {
      writer->Write(render(k));
      ReportProgress(progress, k + 1, count);
    }
    writer->Close();
    return;
  }
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  Require(std::filesystem::is_directory(path), "cannot create the folder " + path.string() +
                                                   (ec ? " (" + ec.message() + ")" : ""));
  for (int k = 0; k < count; ++k) {
    std::vector<uchar> png;
    Require(capture::EncodeImage(".png", render(k), png), "cannot encode frame " + std::to_string(k + 1));
    WriteFileAtomically(path / FrameFileName(k), std::string(png.begin(), png.end()));
    ReportProgress(progress, k + 1, count);
  }
  // Frames beyond this run's last, left by an earlier, longer one, would play on after it.
  for (const auto& entry : std::filesystem::directory_iterator(path)) {
    if (entry.is_regular_file() && FrameIndexOf(entry.path().filename().string()) >= count) {
      std::filesystem::remove(entry.path(), ec);
    }
  }
}

}  // namespace expcap::animation
