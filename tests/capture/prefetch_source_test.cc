// PrefetchingSource (decoding ahead on a thread) hands out exactly the wrapped source's frames and
// errors, in order; and the grey output of VideoReader (VideoReaderOptions::gray) is the luma of
// its BGR output.
#include "expcap/capture/prefetch_source.h"

#include <atomic>
#include <stdexcept>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "capture_test_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/video_reader.h"

namespace expcap::capture {
namespace {

using testing::PatternFrames;
using testing::WriteClip;

// Frames 0..n-1 with the index as their pixel value; throws at frame `throw_at` (-1: never), or
// never ends when n < 0.
class CountingSource : public FrameSource {
 public:
  CountingSource(int n, int throw_at) : n_(n), throw_at_(throw_at) { info_.path = "counting"; }
  bool Read(Frame* frame) override {
    if (next_ == throw_at_) throw Error("counting source: broken at frame " + std::to_string(next_));
    if (n_ >= 0 && next_ >= n_) return false;
    frame->bgr = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(next_ % 256));
    frame->index = next_;
    frame->timestamp_s = 0.04 * next_;
    ++next_;
    ++reads;
    return true;
  }
  const SourceInfo& info() const override { return info_; }
  std::atomic<int> reads{0};

 private:
  int n_, throw_at_, next_ = 0;
  SourceInfo info_;
};

TEST(PrefetchSource, SameFramesAsTheVideoInOrder) {
  expcap::testing::TempDir dir;
  const auto path = dir / "clip.mp4";
  WriteClip(path, PatternFrames(96, 64, 25));
  auto direct = VideoReader::Open(path);
  for (int capacity : {1, 3}) {
    PrefetchOptions options;
    options.capacity = capacity;
    auto direct_again = VideoReader::Open(path);
    PrefetchingSource ahead(VideoReader::Open(path), options);
    EXPECT_EQ(ahead.info().width, 96);
    EXPECT_EQ(ahead.info().frame_count, direct_again->info().frame_count);
    Frame a, b;
    int n = 0;
    while (direct_again->Read(&a)) {
      ASSERT_TRUE(ahead.Read(&b)) << "frame " << n;
      EXPECT_EQ(a.index, b.index);
      EXPECT_EQ(a.timestamp_s, b.timestamp_s);
      EXPECT_EQ(cv::norm(a.bgr, b.bgr, cv::NORM_INF), 0.0) << "frame " << n;
      ++n;
    }
    EXPECT_EQ(n, 25);
    EXPECT_FALSE(ahead.Read(&b));
    EXPECT_FALSE(ahead.Read(&b));  // stays at the end
  }
}

TEST(PrefetchSource, ErrorComesAfterTheFramesBeforeIt) {
  PrefetchingSource ahead(std::make_unique<CountingSource>(100, 7));
  Frame f;
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(ahead.Read(&f));
    EXPECT_EQ(f.index, i);
    EXPECT_EQ(f.bgr.at<cv::Vec3b>(0, 0)[0], i);
  }
  try {
    ahead.Read(&f);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "counting source: broken at frame 7");
  }
  EXPECT_FALSE(ahead.Read(&f));
}

TEST(PrefetchSource, BoundedAndStopsWhenDestroyedEarly) {
  auto source = std::make_unique<CountingSource>(-1, -1);  // endless
  CountingSource* raw = source.get();
  PrefetchOptions options;
  options.capacity = 2;
  {
    PrefetchingSource ahead(std::move(source), options);
    Frame f;
    ASSERT_TRUE(ahead.Read(&f));
    for (int k = 0; k < 200 && raw->reads < 3; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    // One frame handed out, at most `capacity` queued and one being read: memory stays bounded.
    EXPECT_LE(raw->reads.load(), 1 + 2 + 1);
  }  // the destructor returns (no hang) although the source never ends
}

TEST(PrefetchSource, BadOptionsAndNullSource) {
  PrefetchOptions bad;
  bad.capacity = 0;
  EXPECT_THROW(PrefetchingSource(std::make_unique<CountingSource>(3, -1), bad), Error);
  EXPECT_THROW(PrefetchingSource(nullptr), Error);
}

// The grey path: the luma plane range-expanded equals the luma of the BGR output (rounding of two
// conversions apart), with the same size, timestamps and frame count; colour stays empty.
TEST(VideoReaderGray, LumaOfTheBgrFrames) {
  expcap::testing::TempDir dir;
  for (const auto& [name, w, h] : {std::tuple{"even.mp4", 96, 64}, std::tuple{"odd.mp4", 75, 51}}) {
    const auto path = dir / name;
    WriteClip(path, PatternFrames(w, h, 12));
    auto colour = VideoReader::Open(path);
    VideoReaderOptions options;
    options.gray = true;
    auto gray = VideoReader::Open(path, options);
    EXPECT_EQ(gray->info().width, colour->info().width);
    Frame a, b;
    int n = 0;
    while (colour->Read(&a)) {
      ASSERT_TRUE(gray->Read(&b)) << name << " frame " << n;
      EXPECT_TRUE(b.bgr.empty());
      ASSERT_EQ(b.gray.type(), CV_8UC1);
      ASSERT_EQ(b.gray.size(), a.bgr.size());
      EXPECT_EQ(&Pixels(b), &b.gray);
      EXPECT_EQ(a.timestamp_s, b.timestamp_s);
      cv::Mat luma;
      cv::cvtColor(a.bgr, luma, cv::COLOR_BGR2GRAY);
      cv::Mat diff;
      cv::absdiff(luma, b.gray, diff);
      // Chroma rounding moves each BGR channel by a level or two before the luma is taken; a
      // channel clipped at 0 or 255 (saturated colour, the clip's sharp disc edge) loses more.
      EXPECT_LE(cv::norm(diff, cv::NORM_INF), 12.0) << name << " frame " << n;
      EXPECT_LT(cv::countNonZero(diff > 2), diff.total() / 200) << name << " frame " << n;
      EXPECT_LT(cv::mean(diff)[0], 0.75) << name << " frame " << n;
      ++n;
    }
    EXPECT_FALSE(gray->Read(&b));
    EXPECT_EQ(n, 12);
  }
}

}  // namespace
}  // namespace expcap::capture
