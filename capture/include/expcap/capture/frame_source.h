// A small interface for anything that yields frames in order: a video file, a folder of images.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace expcap::capture {

struct Frame {
  cv::Mat bgr;               // 8-bit BGR, width x height of the source
  int64_t index = 0;         // 0-based index in decode order of presentation
  double timestamp_s = 0.0;  // presentation time in seconds from the stream's own timestamps
};

struct SourceInfo {
  std::string path;
  int width = 0, height = 0;   // pixels, as decoded (before any rotation metadata is applied)
  double fps = 0.0;            // average frame rate; 0 if unknown
  double duration_s = 0.0;     // 0 if unknown
  int64_t frame_count = -1;    // from the container; -1 if it does not say
  std::string codec;           // e.g. "h264"; "image" for image folders
  std::string pixel_format;    // e.g. "yuv420p"
  double rotation_deg = 0.0;   // display-matrix rotation metadata (counter-clockwise degrees)
  int64_t bit_rate = 0;        // bits per second, 0 if unknown
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Next frame into *frame; false at the end. Throws expcap::Error on an unrecoverable failure.
  virtual bool Read(Frame* frame) = 0;
  virtual const SourceInfo& info() const = 0;
};

}  // namespace expcap::capture
