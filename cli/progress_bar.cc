#include "progress_bar.h"

#include <unistd.h>

#include <cstdio>

namespace expcap::cli {

ProgressBar::ProgressBar(std::string label, bool quiet)
    : label_(std::move(label)),
      quiet_(quiet),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_ - std::chrono::seconds(1)) {}

ProgressBar::~ProgressBar() { Finish(); }

ProgressFn ProgressBar::AsCallback() {
  return [this](int64_t done, int64_t total) { Update(done, total); };
}

void ProgressBar::Update(int64_t done, int64_t total) {
  if (quiet_) return;
  last_done_ = done;
  last_total_ = total;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  if (tty_) {
    if (now - last_draw_ < std::chrono::milliseconds(100) && !(total > 0 && done >= total)) return;
    last_draw_ = now;
    if (total > 0) {
      const double frac = std::min(1.0, static_cast<double>(done) / static_cast<double>(total));
      constexpr int kWidth = 30;
      const int filled = static_cast<int>(frac * kWidth);
      std::string bar(static_cast<size_t>(filled), '#');
      bar.append(static_cast<size_t>(kWidth - filled), '.');
      const double eta = rate > 0 ? static_cast<double>(total - done) / rate : 0.0;
      std::fprintf(stderr, "\r%s [%s] %3d%% %lld/%lld  %.1f/s  eta %.0fs ", label_.c_str(),
                   bar.c_str(), static_cast<int>(frac * 100), static_cast<long long>(done),
                   static_cast<long long>(total), rate, eta);
    } else {
      std::fprintf(stderr, "\r%s %lld  %.1f/s ", label_.c_str(), static_cast<long long>(done), rate);
    }
    drawn_ = true;
  } else if (total > 0) {
    const int decile = static_cast<int>(10 * done / total);
    if (decile != last_decile_) {
      last_decile_ = decile;
      std::fprintf(stderr, "%s: %d%% (%lld/%lld)\n", label_.c_str(), decile * 10,
                   static_cast<long long>(done), static_cast<long long>(total));
    }
  }
}

void ProgressBar::Finish() {
  // Ends the bar's line, so that a warning or summary printed next starts on its own line; a
  // later Update draws the bar again on a fresh line.
  if (quiet_) return;
  if (drawn_ && tty_) std::fprintf(stderr, "\n");
  drawn_ = false;
  last_draw_ = start_ - std::chrono::seconds(1);
}

}  // namespace expcap::cli
