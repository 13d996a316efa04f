// Progress reporting from long-running library work. Libraries never print; they call a
// ProgressFn, and the CLI turns the calls into a bar on stderr (see cli/progress_bar.h).
#pragma once

#include <cstdint>
#include <functional>

namespace expcap {

// done: units finished so far; total: expected units, or -1 when unknown (e.g. a stream whose
// frame count the container does not state).
using ProgressFn = std::function<void(int64_t done, int64_t total)>;

inline void ReportProgress(const ProgressFn& fn, int64_t done, int64_t total) {
  if (fn) fn(done, total);
}

}  // namespace expcap
