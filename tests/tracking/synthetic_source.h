// A FrameSource over samples::ClipGenerator (frames rendered in memory, no encoding), so tracking
// tests see exactly the generated pixels and can compare with exact ground truth.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>

#include "expcap/capture/frame_source.h"
#include "expcap/landmarks/shape.h"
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

// A track of `gen`'s clip scored against its truth: the mean and worst NME (mean point distance /
// the truth's outer-eye-corner distance) over the successful frames, and how many failed.
struct TruthScore {
  double mean = 0, worst = 0;
  int64_t failed = 0;
};
inline TruthScore ScoreAgainstTruth(const landmarks::ShapeSequence& track,
                                    const samples::ClipGenerator& gen) {
  TruthScore s;
  for (const auto& r : track.frames) {
    if (!r.success) {
      ++s.failed;
      continue;
    }
    const double nme =
        landmarks::NormalizedMeanError(r.shape, gen.TruthInImage(static_cast<int>(r.frame_index)));
    s.mean += nme;
    s.worst = std::max(s.worst, nme);
  }
  s.mean /= static_cast<double>(
      std::max<int64_t>(1, static_cast<int64_t>(track.frames.size()) - s.failed));
  return s;
}

}  // namespace expcap::tracking::testing
