// Broken inputs: each gives expcap::Error naming the file, or (damaged middle) decodes to the end;
// none crashes or hangs.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "capture_test_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/video_reader.h"
#include "test_support.h"

namespace expcap::capture {
namespace {

using expcap::testing::RunCommand;
using expcap::testing::TempDir;
using testing::PatternFrames;
using testing::Psnr;
using testing::WriteClip;

// Opening `path` throws expcap::Error whose message names the file; returns the message.
std::string ExpectOpenError(const std::filesystem::path& path) {
  try {
    auto reader = VideoReader::Open(path);
    Frame frame;
    while (reader->Read(&frame)) {
    }
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.filename().string()), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "not one line: " << message;
    return message;
  }
  ADD_FAILURE() << "no expcap::Error for " << path;
  return {};
}

void TruncateToHalf(const std::filesystem::path& path) {
  std::filesystem::resize_file(path, std::filesystem::file_size(path) / 2);
}

TEST(VideoReaderErrors, MissingFile) {
  TempDir dir;
  EXPECT_NE(ExpectOpenError(dir / "nowhere.mp4").find("no such file"), std::string::npos);
}

TEST(VideoReaderErrors, EmptyFile) {
  TempDir dir;
  const auto path = dir / "empty.mp4";
  std::ofstream(path).close();
  EXPECT_NE(ExpectOpenError(path).find("empty"), std::string::npos);
}

TEST(VideoReaderErrors, TextFileRenamedMp4) {
  TempDir dir;
  const auto path = dir / "notes.mp4";
  std::ofstream(path) << "This is not a video, just some text that was renamed.\n";
  ExpectOpenError(path);
}

TEST(VideoReaderErrors, Folder) {
  TempDir dir;
  ExpectOpenError(dir.path());
}

TEST(VideoReaderErrors, TruncatedMp4) {
  TempDir dir;
  const auto path = dir / "truncated.mp4";
  WriteClip(path, PatternFrames(128, 96, 30));
  TruncateToHalf(path);  // the index (moov) is at the end: gone
  ExpectOpenError(path);
}

// With the index moved to the front (+faststart, as web videos are), half the file opens fine:
// the index then points past the end of the file.
TEST(VideoReaderErrors, TruncatedFaststartMp4) {
  TempDir dir;
  const auto source = dir / "source.mp4";
  const auto path = dir / "truncated_faststart.mp4";
  WriteClip(source, PatternFrames(128, 96, 30));
  const auto r = RunCommand("ffmpeg -v error -i '" + source.string() +
                            "' -c copy -movflags +faststart '" + path.string() + "'");
  if (r.exit_code != 0) GTEST_SKIP() << "ffmpeg binary unavailable: " << r.err;
  TruncateToHalf(path);
  EXPECT_NE(ExpectOpenError(path).find("truncated"), std::string::npos);
}

// Matroska has no index to check at open: a cut file reads its complete frames, then the reader
// notices that the frames end well before the stated duration.
TEST(VideoReaderErrors, TruncatedMkvDetectedAtTheEnd) {
  TempDir dir;
  const auto path = dir / "truncated.mkv";
  constexpr int kFrames = 60;
  WriteClip(path, PatternFrames(128, 96, kFrames));
  TruncateToHalf(path);
  int n = 0;
  try {
    auto reader = VideoReader::Open(path);
    Frame frame;
    while (reader->Read(&frame)) ++n;
    ADD_FAILURE() << "truncation unnoticed after " << n << " frames";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated.mkv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  EXPECT_LT(n, kFrames);
}

// Random bytes over 10% of the file in its middle (the compressed pictures): the reader goes on to
// the end, and the damage shows as corrupt packets, missing frames or wrong pictures.
TEST(VideoReaderErrors, CorruptedMiddleDecodesToTheEnd) {
  for (const std::string ext : {".mp4", ".avi"}) {
    TempDir dir;
    const auto path = dir / ("corrupted" + ext);
    constexpr int kFrames = 50;
    const auto frames = PatternFrames(160, 120, kFrames);
    VideoWriterOptions options;
    options.codec = ext == ".mp4" ? "libx264" : "mpeg4";
    WriteClip(path, frames, options);
    const auto size = std::filesystem::file_size(path);
    {
      std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(static_cast<std::streamoff>(size * 45 / 100));
      std::mt19937 rng(7);
      for (size_t i = 0; i < size / 10; ++i) f.put(static_cast<char>(rng() & 0xFF));
    }
    auto reader = VideoReader::Open(path);
    Frame frame;
    int n = 0, damaged = 0;
    while (reader->Read(&frame)) {
      ASSERT_LT(frame.index, 10 * kFrames);
      const int i = static_cast<int>(frame.index);
      if (i < kFrames && frame.bgr.size() == frames[i].size() && Psnr(frames[i], frame.bgr) < 30) {
        ++damaged;
      }
      ++n;
    }
    std::printf("%s: %d of %d frames decoded, %lld corrupt packets, %d damaged pictures\n",
                ext.c_str(), n, kFrames, static_cast<long long>(reader->corrupt_packets()),
                damaged);
    EXPECT_GT(n, kFrames / 2) << ext << ": decoding stopped at the damage";
    EXPECT_TRUE(reader->corrupt_packets() > 0 || n < kFrames || damaged > 0)
        << ext << ": corruption went unnoticed";
  }
}

TEST(VideoReaderErrors, ReaderOptionsChecked) {
  TempDir dir;
  const auto path = dir / "ok.mp4";
  WriteClip(path, PatternFrames(64, 48, 3));
  VideoReaderOptions options;
  options.threads = -1;
  EXPECT_THROW(VideoReader::Open(path, options), Error);
}

TEST(VideoReaderErrors, OpenFrameSourcePassesErrorsThrough) {
  TempDir dir;
  EXPECT_THROW(OpenFrameSource(dir / "missing.mp4"), Error);
}

}  // namespace
}  // namespace expcap::capture
