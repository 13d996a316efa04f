// Decoding ahead on a thread of its own: a FrameSource that reads another one on a worker thread
// into a small bounded queue, so that decoding (and the colour or grey conversion) of the next
// frames overlaps with whatever the caller does with the current one (tracking, issue 7: the
// decoder then runs on the machine's second core). The frames, their order and every error are
// exactly the wrapped source's: an exception thrown by its Read() is rethrown by the Read() that
// would have returned that frame, after the frames before it. Memory stays bounded by `capacity`
// decoded frames.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

#include "expcap/capture/frame_source.h"

namespace expcap::capture {

struct PrefetchOptions {
  // Decoded frames held ahead of the caller (>= 1). Two or three absorb the jitter between a
  // decode and a track step; more only holds memory (a 720p BGR frame is 2.7 MB).
  int capacity = 3;
  void Check() const;
};

class PrefetchingSource : public FrameSource {
 public:
  // Starts reading `source` at once (its info() is copied first). Throws expcap::Error for a null
  // source or bad options.
  explicit PrefetchingSource(std::unique_ptr<FrameSource> source,
                             const PrefetchOptions& options = {});
  // Stops the worker after the frame it is decoding (never mid-frame) and joins it.
  ~PrefetchingSource() override;
  PrefetchingSource(const PrefetchingSource&) = delete;
  PrefetchingSource& operator=(const PrefetchingSource&) = delete;

  bool Read(Frame* frame) override;
  const SourceInfo& info() const override { return info_; }

 private:
  void Run();

  std::unique_ptr<FrameSource> source_;
  SourceInfo info_;
  size_t capacity_ = 3;
  std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<Frame> queue_;      // decoded, not yet handed out
  std::exception_ptr error_;     // the source's exception, after the frames before it
  bool finished_ = false;        // the source returned false or threw
  bool stop_ = false;            // destructor: the worker leaves after its current frame
  std::thread worker_;           // last member: started when everything above exists
};

}  // namespace expcap::capture
