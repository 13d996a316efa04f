// A FrameSource over samples::ClipGenerator (frames rendered in memory, no encoding), so tracking
// tests see exactly the generated pixels and can compare with exact ground truth.
#pragma once

#include <string>

#include "expcap/capture/frame_source.h"
#include "expcap/samples/synthetic.h"

namespace expcap::tracking::testing {

class GeneratorSource : public capture::FrameSource {
 public:
  explicit GeneratorSource(const samples::ClipGenerator& gen) : gen_(gen) {
    info_.path = "generated";
    info_.width = gen.options().width;
    info_.height = gen.options().height;
    info_.fps = gen.options().fps;
    info_.frame_count = gen.num_frames();
    info_.codec = "generated";
  }
  bool Read(capture::Frame* frame) override {
    if (next_ >= gen_.num_frames()) return false;
    frame->bgr = gen_.RenderFrame(next_);
    frame->index = next_;
    frame->timestamp_s = gen_.TimestampOf(next_);
    ++next_;
    return true;
  }
  const capture::SourceInfo& info() const override { return info_; }

 private:
  const samples::ClipGenerator& gen_;
  capture::SourceInfo info_;
  int next_ = 0;
};

}  // namespace expcap::tracking::testing
