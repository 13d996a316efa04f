// Video decoding with FFmpeg (libavformat, libavcodec, libswscale). No FFmpeg header leaks out of
// this one: the implementation lives behind a pointer in capture/src/.
#pragma once

#include <filesystem>
#include <memory>

#include "expcap/capture/frame_source.h"

namespace expcap::capture {

struct VideoReaderOptions {
  int threads = 0;  // decoder threads (frame threading); 0 = as many as cores
  // Apply the stream's display-matrix rotation (phone recordings are stored sideways with one) as
  // ffmpeg and players do, so frames, and every point measured on them, are upright. Multiples
  // of 90 degrees (with the matrix's mirroring) are applied exactly; another angle is refused
  // (an Error suggesting --no-autorotate). false: frames as stored.
  bool autorotate = true;
  void Check() const;
};

class VideoReader : public FrameSource {
 public:
  // Opens any file FFmpeg can demux and picks its best video stream. Throws expcap::Error
  // naming the file for: missing, empty, not a video, no decodable video stream.
  static std::unique_ptr<VideoReader> Open(const std::filesystem::path& path,
                                           const VideoReaderOptions& options = {});
  ~VideoReader() override;

  // Frames in presentation order, timestamps from best_effort_timestamp * time_base (seconds,
  // relative to the stream's start time). The decoder is drained at the end: no frame is lost.
  bool Read(Frame* frame) override;
  const SourceInfo& info() const override;

  // Seeks so that the next Read() returns the first frame with timestamp >= t_s (seconds).
  void SeekTo(double t_s);

  // Packets the decoder refused (corrupt data); skipped, not fatal.
  int64_t corrupt_packets() const;

  class Impl;

 private:
  explicit VideoReader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace expcap::capture
