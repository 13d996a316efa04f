#include "expcap/capture/letterbox.h"

#include <cmath>
#include <string>

#include "expcap/base/error.h"

namespace expcap::capture {

namespace {

// Whether row (vertical = false) or column (vertical = true) `k` is black in every frame.
bool BarLine(const std::vector<cv::Mat>& frames, int k, bool vertical, const LetterboxOptions& o) {
  for (const cv::Mat& f : frames) {
    const int n = vertical ? f.rows : f.cols;
    int black = 0;
    for (int i = 0; i < n; ++i) {
      const cv::Vec3b& p = vertical ? f.at<cv::Vec3b>(i, k) : f.at<cv::Vec3b>(k, i);
      black += std::max({p[0], p[1], p[2]}) <= o.max_level;
    }
    if (black < o.min_black_fraction * n) return false;
  }
  return true;
}

// How many lines from one border inwards are bar (0 when more than the options allow).
int BarWidth(const std::vector<cv::Mat>& frames, bool vertical, bool from_end,
             const LetterboxOptions& o) {
  const int n = vertical ? frames[0].cols : frames[0].rows;
  const int limit = static_cast<int>(std::floor(o.max_bar_fraction * n));
  int w = 0;
  while (w < n && BarLine(frames, from_end ? n - 1 - w : w, vertical, o)) {
    ++w;
    if (w > limit) return 0;
  }
  return w;
}

}  // namespace

void LetterboxOptions::Check() const {
  Require(max_level >= 0 && max_level <= 255, "letterbox max_level must be in [0, 255]");
  Require(std::isfinite(min_black_fraction) && min_black_fraction > 0 && min_black_fraction <= 1,
          "letterbox min_black_fraction must be in (0, 1]");
  Require(std::isfinite(max_bar_fraction) && max_bar_fraction >= 0 && max_bar_fraction < 0.5,
          "letterbox max_bar_fraction must be in [0, 0.5)");
}

cv::Rect PictureArea(const std::vector<cv::Mat>& frames, const LetterboxOptions& options) {
  options.Check();
  Require(!frames.empty(), "finding black bars: no frames");
  for (const cv::Mat& f : frames) {
    Require(!f.empty() && f.type() == CV_8UC3, "finding black bars: a frame is not 8-bit BGR");
    Require(f.size() == frames[0].size(), "finding black bars: the frames differ in size");
  }
  const int top = BarWidth(frames, false, false, options);
  const int bottom = BarWidth(frames, false, true, options);
  const int left = BarWidth(frames, true, false, options);
  const int right = BarWidth(frames, true, true, options);
  return {left, top, frames[0].cols - left - right, frames[0].rows - top - bottom};
}

cv::Rect PictureArea(const cv::Mat& frame, const LetterboxOptions& options) {
  return PictureArea(std::vector<cv::Mat>{frame}, options);
}

}  // namespace expcap::capture
