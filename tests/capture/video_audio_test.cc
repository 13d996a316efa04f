// The video writer's audio stream: a known tone muxed beside known frames, read back by ffprobe and
// ffmpeg (independent readers): an AAC stream of the right duration, agreeing with the video's
// within a frame, carrying the tone.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "capture_test_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/video_writer.h"
#include "test_support.h"

namespace expcap::capture {
namespace {

std::vector<int16_t> Tone(int rate, double seconds, double hz, int channels = 1) {
  std::vector<int16_t> s;
  const auto n = static_cast<size_t>(std::lround(rate * seconds));
  for (size_t k = 0; k < n; ++k) {
    const auto v = static_cast<int16_t>(std::lround(8000 * std::sin(2 * M_PI * hz * static_cast<double>(k) / rate)));
    for (int c = 0; c < channels; ++c) s.push_back(v);
  }
  return s;
}

nlohmann::json Streams(const std::filesystem::path& path) {
  const auto r = expcap::testing::RunCommand("ffprobe -v error -show_streams -of json '" + path.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out)["streams"];
}

// The decoded audio (mono, at `rate`) as ffmpeg reads it.
std::vector<int16_t> DecodeAudio(const std::filesystem::path& path, const std::filesystem::path& raw, int rate) {
  const auto r = expcap::testing::RunCommand("ffmpeg -v error -y -i '" + path.string() + "' -vn -ac 1 -ar " +
                                             std::to_string(rate) + " -f s16le '" + raw.string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(raw, std::ios::binary);
  std::vector<int16_t> s;
  int16_t x;
  while (in.read(reinterpret_cast<char*>(&x), sizeof x)) s.push_back(x);
  return s;
}

void WriteWithAudio(const std::filesystem::path& path, int frames, double fps, const std::vector<int16_t>& audio,
                    int rate, int channels, bool audio_first) {
  VideoWriterOptions o;
  o.fps = fps;
  o.audio.sample_rate = rate;
  o.audio.channels = channels;
  auto w = VideoWriter::Open(path, 160, 120, o);
  if (audio_first) w->WriteAudio(audio);
  for (int i = 0; i < frames; ++i) {
    w->Write(testing::PatternFrame(160, 120, i));
    // Interleaved as a player would get it: the audio of each frame after the frame.
    if (!audio_first) {
      const size_t per = audio.size() / static_cast<size_t>(frames);
      w->WriteAudio(std::span<const int16_t>(audio).subspan(static_cast<size_t>(i) * per,
                                                           i + 1 == frames ? audio.size() - static_cast<size_t>(i) * per : per));
    }
  }
  w->Close();
  EXPECT_EQ(w->frames_written(), frames);
}

TEST(VideoAudio, AacStreamOfTheRightDurationAgreeingWithTheVideo) {
  if (!testing::HaveFfprobe()) GTEST_SKIP() << "ffprobe not installed";
  expcap::testing::TempDir dir;
  for (const auto& [rate, fps, channels, audio_first] :
       std::vector<std::tuple<int, double, int, bool>>{{22050, 25.0, 1, true}, {48000, 30.0, 2, false}, {16000, 24.0, 1, false}}) {
    const int frames = static_cast<int>(std::lround(2.0 * fps));
    const auto audio = Tone(rate, 2.0, 440, channels);
    const auto path = dir / ("tone_" + std::to_string(rate) + ".mp4");
    WriteWithAudio(path, frames, fps, audio, rate, channels, audio_first);
    const auto streams = Streams(path);
    ASSERT_EQ(streams.size(), 2u);
    double video_s = -1, audio_s = -1;
    for (const auto& s : streams) {
      const double d = std::stod(s["duration"].get<std::string>());
      if (s["codec_type"] == "video") video_s = d;
      if (s["codec_type"] == "audio") {
        audio_s = d;
        EXPECT_EQ(s["codec_name"], "aac");
        EXPECT_EQ(s["channels"], channels);
      }
    }
    EXPECT_NEAR(video_s, 2.0, 1e-6) << rate;
    EXPECT_NEAR(audio_s, 2.0, 1.0 / fps) << rate;
    EXPECT_NEAR(audio_s, video_s, 1.0 / fps) << rate;
    // The decoded audio is the tone: its length, loudness and frequency (zero crossings). A decoder
    // returns whole AAC frames: up to one frame (1024 samples) of the encoder's padding past the
    // end, which the container's duration (checked above) hides from players.
    const auto decoded = DecodeAudio(path, dir / "raw.s16", rate);
    EXPECT_GE(decoded.size() + 2, audio.size() / static_cast<size_t>(channels)) << rate;
    EXPECT_LE(decoded.size(), audio.size() / static_cast<size_t>(channels) + 1024) << rate;
    double sum = 0;
    int crossings = 0;
    const size_t a = decoded.size() / 4, b = 3 * decoded.size() / 4;
    for (size_t k = a; k < b; ++k) {
      sum += static_cast<double>(decoded[k]) * decoded[k];
      crossings += (decoded[k - 1] < 0) != (decoded[k] < 0);
    }
    const double rms = std::sqrt(sum / static_cast<double>(b - a));
    EXPECT_NEAR(rms, 8000 / std::sqrt(2.0), 800) << rate;
    EXPECT_NEAR(crossings / 2.0 / (static_cast<double>(b - a) / rate), 440, 5) << rate;
  }
}

TEST(VideoAudio, RefusesAudioWithoutAnAudioStreamAndBadOptions) {
  expcap::testing::TempDir dir;
  auto w = VideoWriter::Open(dir / "a.mp4", 64, 48);
  const std::vector<int16_t> s(100, 0);
  EXPECT_THROW(w->WriteAudio(s), Error);
  VideoWriterOptions o;
  o.audio.sample_rate = -1;
  EXPECT_THROW(o.Check(), Error);
  o.audio.sample_rate = 22050;
  o.audio.channels = 3;
  EXPECT_THROW(o.Check(), Error);
  o.audio.channels = 2;
  auto stereo = VideoWriter::Open(dir / "b.mp4", 64, 48, o);
  const std::vector<int16_t> odd(101, 0);
  EXPECT_THROW(stereo->WriteAudio(odd), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "b.mp4"));
}

}  // namespace
}  // namespace expcap::capture
