// Two lanes of work on the machine's two cores (issue 7): Run(fn) calls fn(0) on the calling
// thread and fn(1) on a persistent worker thread, and returns when both are done (a fork and a
// join without creating a thread: the tracker runs the block matching of a frame on one lane and
// its fit on the other, once a frame). When the two lanes write disjoint outputs, the results are
// those of calling fn(0) then fn(1) on one thread. The waits spin briefly and then sleep on a
// futex (std::atomic::wait), so an idle worker costs no CPU.
// Not reentrant: one Run at a time per object (the tracker's thread).
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <thread>
#include <type_traits>

namespace expcap {

class TwoLanes {
 public:
  TwoLanes();
  ~TwoLanes();
  TwoLanes(const TwoLanes&) = delete;
  TwoLanes& operator=(const TwoLanes&) = delete;

  // fn(0) here, fn(1) on the worker; an exception from either is rethrown here (the first).
  template <typename Fn>
  void Run(Fn&& fn) {
    using F = std::remove_reference_t<Fn>;
    Job job = [](void* f, int lane) { (*static_cast<F*>(f))(lane); };
    RunJob(job, const_cast<void*>(static_cast<const void*>(&fn)));
  }

 private:
  using Job = void (*)(void*, int);
  void RunJob(Job job, void* arg);
  void Work();

  Job job_ = nullptr;
  void* arg_ = nullptr;
  std::exception_ptr worker_error_;
  std::atomic<uint32_t> posted_{0};  // generation of the last job posted
  std::atomic<uint32_t> done_{0};    // generation of the last job the worker finished
  std::atomic<bool> stop_{false};
  std::thread worker_;  // last: started when the state above exists
};

}  // namespace expcap
