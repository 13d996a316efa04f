// Video encoding with FFmpeg: H.264 (libx264) in MP4 by default.
#pragma once

#include <filesystem>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include <opencv2/core.hpp>

namespace expcap::capture {

// An audio track muxed beside the video: 16-bit PCM given to VideoWriter::WriteAudio, resampled by
// libswresample to what the encoder takes, encoded with FFmpeg's native AAC encoder by default.
struct AudioTrackOptions {
  int sample_rate = 0;   // Hz of the samples given to WriteAudio; 0: the file has no audio stream
  int channels = 1;      // 1 (mono) or 2 (stereo, samples interleaved)
  std::string codec = "aac";
  int64_t bit_rate = 96000;  // bits per second
  void Check() const;
};

struct VideoWriterOptions {
  double fps = 25.0;              // frames per second of the output; timestamps are i / fps
  std::string codec = "libx264";  // any FFmpeg encoder name; falls back to "mpeg4" if missing
  int crf = 18;                   // x264 constant rate factor, 0..51 (lower = better); for mpeg4,
                                  // mjpeg: constant quantiser crf/6; ignored by lossless ffv1
  std::string preset = "veryfast";
  int64_t bit_rate = 0;  // bits per second for codecs without CRF; 0 = chosen from size
  int threads = 0;       // encoder threads, 0 = auto
  AudioTrackOptions audio;  // no audio unless audio.sample_rate > 0
  void Check() const;
};

class VideoWriter {
 public:
  // Container from the extension (.mp4, .mkv, .avi, ...; .gif uses the gif encoder with a fixed
  // 256-colour palette, for drawings). Frame size fixed by the first frame
  // when width/height are 0. Odd sizes: 4:2:0 formats (yuv420p) need even sizes, so an odd width
  // or height is padded by one column/row repeating the last one; the file is then (width+1) x
  // (height+1) and its top-left width x height pixels are the frames given. Writes to a temporary
  // file that Close() renames onto `path`, so an earlier file there survives a failure. Throws
  // expcap::Error.
  static std::unique_ptr<VideoWriter> Open(const std::filesystem::path& path, int width, int height,
                                           const VideoWriterOptions& options = {});
  // Calls Close() if not yet closed, swallowing errors; but when destroyed while an exception
  // unwinds the stack, discards the temporary file instead (no half-written video replaces one).
  ~VideoWriter();

  // Appends one 8-bit BGR frame of the opened size (a different size is an Error).
  void Write(const cv::Mat& bgr);
  // Appends audio samples (interleaved when stereo; audio.sample_rate per second), at any point
  // before Close(). Audio time 0 is video time 0. An Error when the writer has no audio stream.
  void WriteAudio(std::span<const int16_t> samples);
  // Flushes the encoders, writes the trailer and renames into place. Idempotent.
  void Close();

  // Encoder actually used ("mpeg4" when libx264 was asked for but is missing); empty until the
  // encoder is set up (at Open with a size, else at the first Write).
  const std::string& codec_used() const;
  int64_t frames_written() const;
  int64_t audio_samples_written() const;  // per channel

  class Impl;

 private:
  explicit VideoWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace expcap::capture
