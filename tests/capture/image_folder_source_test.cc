#include "expcap/capture/image_folder_source.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "capture_test_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/video_reader.h"
#include "test_support.h"

namespace expcap::capture {
namespace {

using expcap::testing::TempDir;
using testing::PatternFrame;

TEST(ImageFolderSource, ReadsFramesInSortedOrder) {
  TempDir dir;
  // Written out of order, mixed lossless formats and a non-image file that must be ignored.
  const std::vector<std::pair<std::string, int>> files = {
      {"f_0003.png", 3}, {"f_0001.bmp", 1}, {"f_0000.png", 0}, {"f_0002.tif", 2}};
  for (const auto& [name, i] : files) {
    ASSERT_TRUE(cv::imwrite((dir / name).string(), PatternFrame(80, 60, i)));
  }
  std::ofstream(dir / "notes.txt") << "not an image";
  ImageFolderOptions options;
  options.fps = 10.0;
  ImageFolderSource source(dir.path(), options);
  EXPECT_EQ(source.info().width, 80);
  EXPECT_EQ(source.info().height, 60);
  EXPECT_EQ(source.info().frame_count, 4);
  EXPECT_EQ(source.info().codec, "image");
  ASSERT_EQ(source.files().size(), 4u);
  Frame frame;
  int n = 0;
  while (source.Read(&frame)) {
    EXPECT_EQ(frame.index, n);
    EXPECT_DOUBLE_EQ(frame.timestamp_s, n / 10.0);
    EXPECT_EQ(cv::norm(frame.bgr, PatternFrame(80, 60, n), cv::NORM_INF), 0.0) << "frame " << n;
    ++n;
  }
  EXPECT_EQ(n, 4);
}

TEST(ImageFolderSource, RefusesEmptyOrMissingFolder) {
  TempDir dir;
  std::ofstream(dir / "readme.txt") << "no images here";
  try {
    ImageFolderSource source(dir.path());
    FAIL() << "empty folder accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir.path().string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(ImageFolderSource(dir / "missing"), Error);
  ImageFolderOptions options;
  options.fps = 0;
  EXPECT_THROW(options.Check(), Error);
}

TEST(ImageFolderSource, BadImagesNamed) {
  TempDir dir;
  ASSERT_TRUE(cv::imwrite((dir / "a.png").string(), PatternFrame(80, 60, 0)));
  ASSERT_TRUE(cv::imwrite((dir / "b.png").string(), PatternFrame(40, 30, 1)));  // other size
  std::ofstream(dir / "c.png") << "corrupt";
  ImageFolderSource source(dir.path());
  Frame frame;
  ASSERT_TRUE(source.Read(&frame));
  try {
    source.Read(&frame);
    FAIL() << "size change accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("b.png"), std::string::npos) << e.what();
  }
  try {
    source.Read(&frame);
    FAIL() << "corrupt image accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("c.png"), std::string::npos) << e.what();
  }
}

TEST(OpenFrameSource, FolderOrVideo) {
  TempDir dir;
  const auto images = dir / "images";
  std::filesystem::create_directories(images);
  ASSERT_TRUE(cv::imwrite((images / "0.png").string(), PatternFrame(32, 24, 0)));
  auto folder = OpenFrameSource(images);
  EXPECT_NE(dynamic_cast<ImageFolderSource*>(folder.get()), nullptr);
  const auto video = dir / "v.mkv";
  testing::WriteClip(video, testing::PatternFrames(32, 24, 2));
  auto reader = OpenFrameSource(video);
  EXPECT_NE(dynamic_cast<VideoReader*>(reader.get()), nullptr);
  EXPECT_EQ(reader->info().codec, "h264");
}

}  // namespace
}  // namespace expcap::capture
