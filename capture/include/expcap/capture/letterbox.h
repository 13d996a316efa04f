// Black bars encoded into a video's picture (letterbox rows at the top or bottom, pillarbox
// columns at the sides): some recordings carry them (lp_d0: the bottom 27 rows of 512, lp_d14: the
// left 60 columns), and a picture shown beside a drawing, or a background modelled from the frame
// border, should leave them out. A bar is found from the frame border inwards: a row (column) is
// bar when nearly all its pixels are near black in every frame looked at, so dark content (a black
// jumper at the bottom of one frame) that changes or has any texture is not taken for a bar.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace expcap::capture {

struct LetterboxOptions {
  // A pixel is "black" when its largest channel is at most this (8-bit): bars decode to 0-16,
  // their first row or column a little brighter from chroma bleeding (13 in lp_d0).
  int max_level = 24;
  // A row or column is bar when at least this fraction of its pixels are black.
  double min_black_fraction = 0.99;
  // Bars wider than this fraction of the frame's height (rows) or width (columns) on one side are
  // not believed (a dark picture), and none is cropped on that side.
  double max_bar_fraction = 0.25;
  void Check() const;  // throws expcap::Error naming the bad field
};

// The picture area of `frames` (8-bit BGR, all the same size, at least one): the rectangle inside
// the bars common to every frame, in pixels. The whole frame when there are no bars. Throws
// expcap::Error for no frames, an empty or non-BGR frame or frames of different sizes.
cv::Rect PictureArea(const std::vector<cv::Mat>& frames, const LetterboxOptions& options = {});
cv::Rect PictureArea(const cv::Mat& frame, const LetterboxOptions& options = {});

}  // namespace expcap::capture
