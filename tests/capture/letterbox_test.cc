// capture::PictureArea: black bars of known widths on generated pictures are found exactly; dark
// content is not taken for a bar.
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "expcap/base/error.h"
#include "expcap/capture/letterbox.h"

namespace expcap::capture {
namespace {

// A textured picture (random blocks of colour, never near black), w x h.
cv::Mat Picture(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> level(40, 255);
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; y += 8) {
    for (int x = 0; x < w; x += 8) {
      cv::rectangle(m, cv::Rect(x, y, 8, 8), cv::Scalar(level(rng), level(rng), level(rng)), cv::FILLED);
    }
  }
  return m;
}

// `picture` inside bars (top, bottom, left, right), the bars near black with codec-like noise
// (0..max) and a brighter first line next to the picture, as decoded bars look.
cv::Mat WithBars(const cv::Mat& picture, int top, int bottom, int left, int right, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(0, 8);
  cv::Mat m(picture.rows + top + bottom, picture.cols + left + right, CV_8UC3);
  for (int y = 0; y < m.rows; ++y) {
    for (int x = 0; x < m.cols; ++x) {
      const int n = noise(rng);
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(n, n, n);
    }
  }
  if (top > 0) m.row(top - 1).setTo(cv::Scalar(13, 4, 9));
  picture.copyTo(m(cv::Rect(left, top, picture.cols, picture.rows)));
  return m;
}

TEST(PictureArea, BarsOfKnownWidthsAreFoundExactly) {
  struct Case { int top, bottom, left, right; };
  for (const Case c : {Case{0, 27, 0, 0}, Case{0, 0, 60, 0}, Case{12, 12, 0, 0}, Case{3, 5, 7, 11},
                       Case{0, 0, 0, 0}}) {
    const cv::Mat pic = Picture(200, 150, 1);
    const cv::Mat frame = WithBars(pic, c.top, c.bottom, c.left, c.right, 2);
    const cv::Rect area = PictureArea(frame);
    EXPECT_EQ(area, cv::Rect(c.left, c.top, pic.cols, pic.rows))
        << c.top << " " << c.bottom << " " << c.left << " " << c.right;
  }
}

TEST(PictureArea, DarkContentIsNotABar) {
  // A picture whose bottom 20 rows are a black jumper in one frame, textured in the next: no bar.
  cv::Mat a = Picture(160, 120, 3), b = Picture(160, 120, 4);
  a.rowRange(100, 120).setTo(cv::Scalar(5, 5, 5));
  EXPECT_EQ(PictureArea(std::vector<cv::Mat>{a, b}), cv::Rect(0, 0, 160, 120));
  // ... while one frame alone cannot tell: it is cropped.
  EXPECT_EQ(PictureArea(a), cv::Rect(0, 0, 160, 100));
  // A dark bottom with a few bright pixels in each row (2 %) is content, not bar.
  cv::Mat c = Picture(160, 120, 5);
  c.rowRange(100, 120).setTo(cv::Scalar(5, 5, 5));
  for (int y = 100; y < 120; ++y) {
    for (int x = 0; x < 160; x += 40) c.at<cv::Vec3b>(y, x + y % 7) = cv::Vec3b(200, 200, 200);
  }
  EXPECT_EQ(PictureArea(c), cv::Rect(0, 0, 160, 120));
  // A black frame, or a bar beyond max_bar_fraction, is not cropped.
  EXPECT_EQ(PictureArea(cv::Mat(90, 90, CV_8UC3, cv::Scalar::all(0))), cv::Rect(0, 0, 90, 90));
  const cv::Mat tall = WithBars(Picture(100, 40, 6), 0, 60, 0, 0, 7);
  EXPECT_EQ(PictureArea(tall), cv::Rect(0, 0, 100, 100));
}

TEST(PictureArea, BadInputIsAnError) {
  EXPECT_THROW(PictureArea(std::vector<cv::Mat>{}), Error);
  EXPECT_THROW(PictureArea(cv::Mat()), Error);
  EXPECT_THROW(PictureArea(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))), Error);
  EXPECT_THROW(PictureArea(std::vector<cv::Mat>{cv::Mat(10, 10, CV_8UC3), cv::Mat(10, 12, CV_8UC3)}),
               Error);
  LetterboxOptions o;
  o.max_bar_fraction = 0.5;
  EXPECT_THROW(PictureArea(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(0)), o), Error);
}

}  // namespace
}  // namespace expcap::capture
