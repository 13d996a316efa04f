#include "expcap/capture/prefetch_source.h"

#include <string>
#include <utility>

#include "expcap/base/error.h"

namespace expcap::capture {

void PrefetchOptions::Check() const {
  Require(capacity >= 1 && capacity <= 64,
          "prefetch capacity must be in [1, 64] frames, got " + std::to_string(capacity));
}

PrefetchingSource::PrefetchingSource(std::unique_ptr<FrameSource> source,
                                     const PrefetchOptions& options)
    : source_(std::move(source)) {
  options.Check();
  Require(source_ != nullptr, "prefetching source: no source to read");
  info_ = source_->info();
  capacity_ = static_cast<size_t>(options.capacity);
  worker_ = std::thread([this] { Run(); });
}

PrefetchingSource::~PrefetchingSource() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  not_full_.notify_all();
  worker_.join();
}

void PrefetchingSource::Run() {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      not_full_.wait(lock, [&] { return stop_ || queue_.size() < capacity_; });
      if (stop_) return;
    }
    Frame frame;
    bool more = false;
    std::exception_ptr error;
    try {
      more = source_->Read(&frame);
    } catch (...) {
      error = std::current_exception();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (more) {
        queue_.push_back(std::move(frame));
      } else {
        error_ = error;
        finished_ = true;
      }
    }
    not_empty_.notify_one();
    if (!more) return;
  }
}

bool PrefetchingSource::Read(Frame* frame) {
  Require(frame != nullptr, "prefetching source: null frame");
  std::unique_lock<std::mutex> lock(mutex_);
  not_empty_.wait(lock, [&] { return !queue_.empty() || finished_; });
  if (queue_.empty()) {
    // Every frame before the end (or the failure) has been handed out.
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    return false;
  }
  *frame = std::move(queue_.front());
  queue_.pop_front();
  lock.unlock();
  not_full_.notify_one();
  return true;
}

}  // namespace expcap::capture
