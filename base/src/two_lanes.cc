#include "expcap/base/two_lanes.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace expcap {
namespace {

// Busy-wait rounds (a few microseconds) before sleeping on the futex: a short gap between two
// Run calls costs no system call, a long one no CPU (the machine is shared).
constexpr int kSpinRounds = 256;

inline void Pause() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#endif
}

// Waits until `value` differs from `old`: spins, then sleeps on the atomic.
void WaitChange(const std::atomic<uint32_t>& value, uint32_t old) {
  for (int i = 0; i < kSpinRounds; ++i) {
    if (value.load(std::memory_order_acquire) != old) return;
    Pause();
  }
  while (value.load(std::memory_order_acquire) == old) value.wait(old, std::memory_order_acquire);
}

}  // namespace

TwoLanes::TwoLanes() : worker_([this] { Work(); }) {}

TwoLanes::~TwoLanes() {
  stop_.store(true, std::memory_order_release);
  posted_.fetch_add(1, std::memory_order_acq_rel);
  posted_.notify_one();
  worker_.join();
}

void TwoLanes::Work() {
  uint32_t seen = 0;
  for (;;) {
    WaitChange(posted_, seen);
    seen = posted_.load(std::memory_order_acquire);
    if (stop_.load(std::memory_order_acquire)) return;
    try {
      job_(arg_, 1);
    } catch (...) {
      worker_error_ = std::current_exception();
    }
    done_.store(seen, std::memory_order_release);
    done_.notify_one();
  }
}

void TwoLanes::RunJob(Job job, void* arg) {
  job_ = job;
  arg_ = arg;
  worker_error_ = nullptr;
  const uint32_t generation = posted_.fetch_add(1, std::memory_order_acq_rel) + 1;
  posted_.notify_one();
  std::exception_ptr mine;
  try {
    job(arg, 0);
  } catch (...) {
    mine = std::current_exception();
  }
  uint32_t d = done_.load(std::memory_order_acquire);
  while (d != generation) {
    WaitChange(done_, d);
    d = done_.load(std::memory_order_acquire);
  }
  if (mine) std::rethrow_exception(mine);
  if (worker_error_) std::rethrow_exception(worker_error_);
}

}  // namespace expcap
