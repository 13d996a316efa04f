// A small interface for anything that yields frames in order: a video file, a folder of images.
#pragma once

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace expcap::capture {

struct Frame {
  cv::Mat bgr;               // 8-bit BGR, width x height of the source (empty if gray is set)
  // 8-bit luma instead of bgr, from a source asked for grey only (VideoReaderOptions::gray).
  cv::Mat gray;
  int64_t index = 0;         // 0-based index in decode order of presentation
  double timestamp_s = 0.0;  // presentation time in seconds from the stream's own timestamps
};

// The frame's pixels, whichever the source delivered: bgr, or gray when bgr is empty.
inline const cv::Mat& Pixels(const Frame& frame) { return frame.bgr.empty() ? frame.gray : frame.bgr; }

struct SourceInfo {
  std::string path;
  int width = 0, height = 0;   // pixels of the frames Read() delivers (after autorotation)
  double fps = 0.0;            // average frame rate; 0 if unknown
  double duration_s = 0.0;     // 0 if unknown
  int64_t frame_count = -1;    // from the container; -1 if it does not say
  std::string codec;           // e.g. "h264"; "image" for image folders
  std::string pixel_format;    // e.g. "yuv420p"
  double rotation_deg = 0.0;   // display-matrix rotation metadata as stored (counter-clockwise
                               // degrees, as ffprobe reports it), whether applied or not
  // Clockwise degrees (0, 90, 180, 270) the reader turned the stored frames by to deliver them
  // upright; 0 without rotation metadata or with autorotation off. The stored (coded) size is
  // height x width when this is 90 or 270.
  int applied_rotation_deg = 0;
  bool applied_mirror = false;  // the display matrix also mirrors (rare; applied as ffmpeg does)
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
