// Decode-only throughput of the capture library: the baseline the tracking benchmarks compare
// against (tracking can never be faster than decoding the video).
//   EXPCAP_BENCH_VIDEO=/path/to/clip.mp4 ./decode_bench   decode that file
//   ./decode_bench                                        decode a generated 720p H.264 clip
// Items per second = frames decoded and converted to BGR per second.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/capture/video_reader.h"
#include "expcap/capture/video_writer.h"

namespace {

namespace fs = std::filesystem;
using expcap::capture::Frame;
using expcap::capture::VideoReader;
using expcap::capture::VideoReaderOptions;

// A 5 s 1280x720 25 fps clip of moving gradients and shapes, written once per process.
fs::path GeneratedClip() {
  static const fs::path path = [] {
    const fs::path p = fs::temp_directory_path() / "expcap_decode_bench_720p.mp4";
    constexpr int kW = 1280, kH = 720, kFrames = 125;
    auto writer = expcap::capture::VideoWriter::Open(p, kW, kH);
    cv::Mat bgr(kH, kW, CV_8UC3);
    for (int i = 0; i < kFrames; ++i) {
      for (int y = 0; y < kH; ++y) {
        auto* row = bgr.ptr<cv::Vec3b>(y);
        for (int x = 0; x < kW; ++x) {
          row[x] = cv::Vec3b(static_cast<uchar>(128 + 100 * std::sin(0.02 * (x + 4 * i))),
                             static_cast<uchar>(128 + 100 * std::cos(0.03 * (y - 3 * i))),
                             static_cast<uchar>((x + y + 2 * i) / 8));
        }
      }
      cv::circle(bgr, cv::Point((9 * i) % kW, kH / 2), 80, cv::Scalar(30, 220, 240), cv::FILLED);
      writer->Write(bgr);
    }
    writer->Close();
    return p;
  }();
  return path;
}

fs::path BenchVideo() {
  const char* env = std::getenv("EXPCAP_BENCH_VIDEO");
  return (env != nullptr && *env != '\0') ? fs::path(env) : GeneratedClip();
}

// state.range(0): decoder threads (0 = auto).
void BM_DecodeToBgr(benchmark::State& state) {
  const fs::path video = BenchVideo();
  VideoReaderOptions options;
  options.threads = static_cast<int>(state.range(0));
  int64_t frames = 0;
  for (auto _ : state) {
    auto reader = VideoReader::Open(video, options);
    Frame frame;
    while (reader->Read(&frame)) {
      benchmark::DoNotOptimize(frame.bgr.data);
      ++frames;
    }
  }
  state.SetItemsProcessed(frames);
  state.SetLabel(video.filename().string());
}
BENCHMARK(BM_DecodeToBgr)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
