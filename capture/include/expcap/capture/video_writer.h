// Video encoding with FFmpeg: H.264 (libx264) in MP4 by default.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace expcap::capture {

struct VideoWriterOptions {
  double fps = 25.0;             // frames per second of the output; timestamps are i / fps
  std::string codec = "libx264"; // any FFmpeg encoder name; falls back to "mpeg4" if missing
  int crf = 18;                  // x264 constant rate factor (lower = better); other codecs: quality
  std::string preset = "veryfast";
  int64_t bit_rate = 0;          // bits per second for codecs without CRF; 0 = chosen from size
  int threads = 0;               // encoder threads, 0 = auto
  void Check() const;
};

class VideoWriter {
 public:
  // Container from the extension (.mp4, .mkv, .avi, ...). Frame size fixed by the first frame
  // unless given here. Writes to a temporary file that Close() renames onto `path`, so an earlier
  // file there survives a failure. Throws expcap::Error.
  static std::unique_ptr<VideoWriter> Open(const std::filesystem::path& path, int width,
                                           int height, const VideoWriterOptions& options = {});
  ~VideoWriter();  // Calls Close() if not yet closed, swallowing errors.

  // Appends one 8-bit BGR frame of the opened size (a different size is an Error).
  void Write(const cv::Mat& bgr);
  // Flushes the encoder, writes the trailer and renames into place. Idempotent.
  void Close();

  const std::string& codec_used() const;
  int64_t frames_written() const;

  class Impl;

 private:
  explicit VideoWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace expcap::capture
