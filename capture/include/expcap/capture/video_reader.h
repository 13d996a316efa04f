// Video decoding with FFmpeg (libavformat, libavcodec, libswscale). No FFmpeg header leaks out of
// this one: the implementation lives behind a pointer in capture/src/.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "expcap/capture/frame_source.h"

namespace expcap::capture {

struct VideoReaderOptions {
  int threads = 0;  // decoder threads (frame threading); 0 = as many as cores
  // Apply the stream's display-matrix rotation (phone recordings are stored sideways with one) as
  // ffmpeg and players do, so frames, and every point measured on them, are upright. Multiples
  // of 90 degrees (with the matrix's mirroring) are applied exactly; another angle is refused
  // (an Error suggesting --no-autorotate). false: frames as stored.
  bool autorotate = true;
  // Largest frame (width x height, pixels) opened or decoded; a larger one is an Error. A damaged
  // header can claim any size, and decoding one frame costs about 4.5 bytes a pixel (decoder
  // planes and the BGR copy): the default, 8192 x 8192, bounds that near 300 MB.
  int64_t max_frame_pixels = int64_t{8192} * 8192;
  // Deliver 8-bit luma (Frame::gray, full range 0-255, swscale's conversion to GRAY8) instead of
  // BGR (Frame::bgr stays empty): for consumers that need no colour (the tracker, issue 7). For
  // YUV video it is the Y plane range-expanded, no chroma work: a 360x288 frame's conversion
  // costs a fraction of the BGR one.
  bool gray = false;
  void Check() const;
};

class VideoReader : public FrameSource {
 public:
  // Opens any file FFmpeg can demux and picks its best video stream. Throws expcap::Error
  // naming the file for: missing, empty, not a video, no decodable video stream.
  static std::unique_ptr<VideoReader> Open(const std::filesystem::path& path,
                                           const VideoReaderOptions& options = {});
  // The same from a whole container held in memory (read through a custom AVIOContext, seekable):
  // the fuzz target of the video reader and tests of damaged files. `name` stands for the path in
  // errors and info().path. Throws as Open().
  static std::unique_ptr<VideoReader> OpenBuffer(std::string bytes, const std::string& name,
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
