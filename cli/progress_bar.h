// A progress bar on stderr: redrawn in place when stderr is a terminal, a line every ~10% when
// it is not (logs stay readable), nothing when quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "expcap/base/progress.h"

namespace expcap::cli {

class ProgressBar {
 public:
  ProgressBar(std::string label, bool quiet);
  ~ProgressBar();  // Finishes the line if something was drawn.
  void Update(int64_t done, int64_t total);
  // Ends the bar's line (before a warning or a summary); Update may draw it again afterwards.
  void Finish();
  // A ProgressFn that forwards to this bar; the bar must outlive it.
  ProgressFn AsCallback();

 private:
  std::string label_;
  bool quiet_;
  bool tty_;
  bool drawn_ = false;
  int last_decile_ = -1;
  int64_t last_done_ = 0;
  int64_t last_total_ = -1;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace expcap::cli
