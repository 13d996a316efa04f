// Cost of the block-matching tracker (paper 6.1) per frame for the 59 points, against the same
// frames through OpenCV's pyramidal Lucas-Kanade (calcOpticalFlowPyrLK) and dlib's shape
// predictor, all in this run on frames held in memory (decoding is bench/decode_bench.cc; whole
// runs with decoding are bench/run.sh).
//   ./track_bench                                  generated 1280x720 face clip (samples)
//   EXPCAP_BENCH_VIDEO=/path/clip.mp4 ./track_bench   also the first 150 frames of a real clip
// Items per second = frames per second (BM_Match*: matches per second).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "expcap/capture/video_reader.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/block_matcher.h"
#include "expcap/tracking/block_tracker.h"
#include "expcap/tracking/face_detector.h"

namespace {

using namespace expcap;

struct Clip {
  std::vector<cv::Mat> frames;  // 8-bit BGR
  landmarks::Shape first;       // first frame's points
};

// 60 frames of a generated 720p face (IOD 200 px) with head motion, noise and lighting drift.
const Clip& Generated720p() {
  static const Clip clip = [] {
    samples::ClipOptions o;
    o.width = 1280;
    o.height = 720;
    o.iod_px = 200;
    o.frames = 60;
    o.head.translation_px = 20;
    o.head.rotation_deg = 4;
    o.noise_sigma = 2;
    o.lighting_drift = 0.3;
    const samples::ClipGenerator gen(samples::MakePerson(0, 5, 200.0), o);
    Clip c;
    for (int k = 0; k < gen.num_frames(); ++k) c.frames.push_back(gen.RenderFrame(k));
    c.first = gen.TruthInImage(0);
    return c;
  }();
  return clip;
}

tracking::FaceLandmarkDetector* Detector() {
  static std::unique_ptr<tracking::FaceLandmarkDetector> d = [] {
    try {
      return std::make_unique<tracking::FaceLandmarkDetector>();
    } catch (const std::exception&) {
      return std::unique_ptr<tracking::FaceLandmarkDetector>();
    }
  }();
  return d.get();
}

// The first 150 frames of EXPCAP_BENCH_VIDEO, first-frame points from dlib; empty if unset.
const Clip& RealClip() {
  static const Clip clip = [] {
    Clip c;
    const char* path = std::getenv("EXPCAP_BENCH_VIDEO");
    if (path == nullptr || Detector() == nullptr) return c;
    auto reader = capture::VideoReader::Open(path);
    capture::Frame f;
    while (c.frames.size() < 150 && reader->Read(&f)) c.frames.push_back(f.bgr.clone());
    if (c.frames.empty()) return c;
    const auto d = Detector()->DetectLargest(c.frames[0]);
    if (!d) {
      c.frames.clear();
      return c;
    }
    c.first = d->shape_in_image;
    return c;
  }();
  return clip;
}

const Clip& ClipOf(int which) { return which == 0 ? Generated720p() : RealClip(); }

// BlockTracker::Track over the clip (restarting at the end), default options but `strategy`.
void BM_BlockTracker(benchmark::State& state) {
  const Clip& clip = ClipOf(static_cast<int>(state.range(0)));
  if (clip.frames.empty()) {
    state.SkipWithError("no clip (set EXPCAP_BENCH_VIDEO and install the dlib model)");
    return;
  }
  tracking::BlockTrackerOptions o;
  o.match.strategy = static_cast<tracking::SearchStrategy>(state.range(1));
  tracking::BlockTracker tracker(o);
  tracker.Start(clip.frames[0], clip.first);
  size_t k = 1;
  int64_t evaluations = 0;
  for (auto _ : state) {
    if (k == clip.frames.size() || tracker.lost()) {
      state.PauseTiming();
      tracker.Start(clip.frames[0], clip.first);
      k = 1;
      state.ResumeTiming();
    }
    const tracking::TrackStep step = tracker.Track(clip.frames[k++]);
    evaluations += step.evaluations;
    benchmark::DoNotOptimize(step.shape_in_image);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["cost_evals_per_frame"] =
      benchmark::Counter(static_cast<double>(evaluations) / static_cast<double>(state.iterations()));
  state.SetLabel(std::string(tracking::SearchStrategyName(o.match.strategy)) +
                 (state.range(0) == 0 ? " generated-720p" : " real"));
}
BENCHMARK(BM_BlockTracker)
    ->ArgsProduct({{0, 1},
                   {static_cast<int>(tracking::SearchStrategy::kDiamond),
                    static_cast<int>(tracking::SearchStrategy::kPyramid),
                    static_cast<int>(tracking::SearchStrategy::kFull)}})
    ->Unit(benchmark::kMicrosecond);

// OpenCV's pyramidal LK for the same 59 points (21x21 window, 3 levels: OpenCV's defaults),
// including the grey conversion the block tracker also does.
void BM_OpenCvPyrLK(benchmark::State& state) {
  const Clip& clip = ClipOf(static_cast<int>(state.range(0)));
  if (clip.frames.empty()) {
    state.SkipWithError("no clip");
    return;
  }
  std::vector<cv::Point2f> pts;
  for (const auto& p : clip.first.points) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  cv::Mat prev, next;
  cv::cvtColor(clip.frames[0], prev, cv::COLOR_BGR2GRAY);
  std::vector<cv::Point2f> out;
  std::vector<uchar> status;
  std::vector<float> err;
  size_t k = 1;
  for (auto _ : state) {
    if (k == clip.frames.size()) k = 1;
    cv::cvtColor(clip.frames[k++], next, cv::COLOR_BGR2GRAY);
    cv::calcOpticalFlowPyrLK(prev, next, pts, out, status, err);
    std::swap(prev, next);
    pts.swap(out);
    benchmark::DoNotOptimize(pts.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(state.range(0) == 0 ? "generated-720p" : "real");
}
BENCHMARK(BM_OpenCvPyrLK)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// dlib's shape predictor in the face box (the per-frame baseline without detection) and the
// HOG detector + predictor (what DlibTrackVideo costs when it has to detect).
void BM_DlibRefit(benchmark::State& state) {
  const Clip& clip = ClipOf(static_cast<int>(state.range(0)));
  if (clip.frames.empty() || Detector() == nullptr) {
    state.SkipWithError("no clip or no dlib model");
    return;
  }
  const cv::Rect box = tracking::DlibBoxFromShape(clip.first);
  size_t k = 0;
  for (auto _ : state) {
    if (k == clip.frames.size()) k = 0;
    benchmark::DoNotOptimize(Detector()->Refit(clip.frames[k++], box));
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(state.range(0) == 0 ? "generated-720p" : "real");
}
BENCHMARK(BM_DlibRefit)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_DlibDetect(benchmark::State& state) {
  const Clip& clip = ClipOf(static_cast<int>(state.range(0)));
  if (clip.frames.empty() || Detector() == nullptr) {
    state.SkipWithError("no clip or no dlib model");
    return;
  }
  size_t k = 0;
  for (auto _ : state) {
    if (k == clip.frames.size()) k = 0;
    benchmark::DoNotOptimize(Detector()->DetectLargest(clip.frames[k++]));
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(state.range(0) == 0 ? "generated-720p" : "real");
}
BENCHMARK(BM_DlibDetect)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// One point's match (template vs window, default block and search) per strategy and cost: the
// matching floor.
void BM_MatchBlock(benchmark::State& state) {
  const Clip& clip = Generated720p();
  cv::Mat gray0, gray1;
  cv::cvtColor(clip.frames[0], gray0, cv::COLOR_BGR2GRAY);
  cv::cvtColor(clip.frames[1], gray1, cv::COLOR_BGR2GRAY);
  tracking::BlockMatchOptions o;
  o.strategy = static_cast<tracking::SearchStrategy>(state.range(0));
  o.cost = static_cast<tracking::MatchCost>(state.range(1));
  const Eigen::Vector2d p = clip.first[landmarks::kNoseBottom];
  tracking::Patch t, w, th, wh;
  tracking::SamplePatch(gray0, tracking::PatchToImage(landmarks::IdentityAffine(), p, o.block), o.block, &t);
  tracking::SamplePatch(gray1, tracking::PatchToImage(landmarks::IdentityAffine(), p, o.window()), o.window(), &w);
  tracking::SamplePatch(gray0, tracking::PatchToImage(landmarks::IdentityAffine(), p, tracking::HalfBlock(o), 2.0),
                        tracking::HalfBlock(o), &th);
  tracking::SamplePatch(gray1, tracking::PatchToImage(landmarks::IdentityAffine(), p, tracking::HalfWindow(o), 2.0),
                        tracking::HalfWindow(o), &wh);
  for (auto _ : state) benchmark::DoNotOptimize(tracking::MatchBlock(t, w, o, {0, 0}, &th, &wh));
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(std::string(tracking::SearchStrategyName(o.strategy)) + "/" +
                 std::string(tracking::MatchCostName(o.cost)));
}
BENCHMARK(BM_MatchBlock)
    ->ArgsProduct({{0, 1, 2}, {0, 1, 2}})
    ->Unit(benchmark::kNanosecond);

}  // namespace

BENCHMARK_MAIN();
