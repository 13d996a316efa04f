// dlib per frame on real clips: the cost of the per-frame baseline and of automatic
// initialisation, and how often dlib finds the face. For each clip (frames decoded into memory
// first, so decoding is not timed):
//   detect+predict  HOG face detection + 68-point shape predictor on every frame
//   predict-only    shape predictor alone in the previous frame's detection box (Refit)
//   detect-near     the detector on the pyramid levels of the previous frame's face (DetectNear,
//                   a lost track's re-detection); same: its box is detect+predict's
//   dlib track      tracking::DlibTrackVideo (refit, detection only when lost)
//   segment         capture::SegmentFace with the colour model learned in frame 0's face box
// and, with --synthetic, dlib on the generated faces of expcap::samples against their truth.
//
//   dlib_bench [VIDEO...] [--max-frames N] [--synthetic N_PERSONS]
// Without VIDEO it runs every .mp4 in $EXPCAP_SHARED_DATA/videos (default ../shared/data).
// Times are ms per frame: wall clock and process CPU time (the library calls are single-threaded
// apart from OpenCV's internal parallel loops). NME columns compare against per-frame detection.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "expcap/base/error.h"
#include "expcap/capture/skin_segmentation.h"
#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/shape.h"
#include "expcap/samples/synthetic.h"
#include "expcap/tracking/dlib_tracker.h"
#include "expcap/tracking/face_detector.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace expcap;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// CPU time of this process in ms: on a loaded machine wall time overstates the cost.
double CpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

class MemorySource : public capture::FrameSource {
 public:
  MemorySource(const std::vector<capture::Frame>& frames, capture::SourceInfo info)
      : frames_(frames), info_(std::move(info)) {}
  bool Read(capture::Frame* frame) override {
    if (next_ >= frames_.size()) return false;
    *frame = frames_[next_++];
    return true;
  }
  const capture::SourceInfo& info() const override { return info_; }

 private:
  const std::vector<capture::Frame>& frames_;
  capture::SourceInfo info_;
  size_t next_ = 0;
};

void BenchClip(const fs::path& clip, int64_t max_frames, tracking::FaceLandmarkDetector& detector) {
  auto reader = capture::VideoReader::Open(clip);
  std::vector<capture::Frame> frames;
  capture::Frame f;
  while ((max_frames < 0 || static_cast<int64_t>(frames.size()) < max_frames) && reader->Read(&f)) {
    f.bgr = f.bgr.clone();
    frames.push_back(f);
  }
  if (frames.empty()) {
    std::printf("%-16s no frames\n", clip.filename().string().c_str());
    return;
  }
  const size_t n = frames.size();

  // detect+predict on every frame
  std::vector<std::optional<tracking::Detection>> dets(n);
  auto t0 = Clock::now();
  double c0 = CpuMs();
  for (size_t k = 0; k < n; ++k) dets[k] = detector.DetectLargest(frames[k].bgr);
  const double detect_ms = MsSince(t0) / static_cast<double>(n);
  const double detect_cpu = (CpuMs() - c0) / static_cast<double>(n);
  const auto found = std::count_if(dets.begin(), dets.end(), [](const auto& d) { return d.has_value(); });

  // predict-only in the previous frame's box
  int refits = 0;
  double nme_sum = 0;
  t0 = Clock::now();
  c0 = CpuMs();
  for (size_t k = 1; k < n; ++k) {
    if (!dets[k - 1]) continue;
    const tracking::Detection r = detector.Refit(frames[k].bgr, dets[k - 1]->box);
    ++refits;
    if (dets[k]) nme_sum += landmarks::NormalizedMeanError(r.shape_in_image, dets[k]->shape_in_image);
  }
  const double refit_ms = refits > 0 ? MsSince(t0) / refits : 0.0;
  const double refit_cpu = refits > 0 ? (CpuMs() - c0) / refits : 0.0;

  // detect-near: the detector on the pyramid levels of the previous frame's face alone
  // (FaceLandmarkDetector::DetectNear, how a lost track re-detects); "same" counts the frames whose
  // box is detect+predict's
  int near_calls = 0, near_same = 0;
  t0 = Clock::now();
  c0 = CpuMs();
  for (size_t k = 1; k < n; ++k) {
    if (!dets[k - 1]) continue;
    const auto near = detector.DetectNear(frames[k].bgr, tracking::DlibBoxFromShape(dets[k - 1]->shape_in_image));
    ++near_calls;
    if (near && dets[k] && near->box == dets[k]->box) ++near_same;
  }
  const double near_ms = near_calls > 0 ? MsSince(t0) / near_calls : 0.0;
  const double near_cpu = near_calls > 0 ? (CpuMs() - c0) / near_calls : 0.0;

  // the baseline tracker
  MemorySource source(frames, reader->info());
  tracking::DlibTrackStats stats;
  t0 = Clock::now();
  c0 = CpuMs();
  const auto seq = tracking::DlibTrackVideo(source, detector, {}, {}, &stats);
  const double track_ms = MsSince(t0) / static_cast<double>(n);
  const double track_cpu = (CpuMs() - c0) / static_cast<double>(n);
  double track_nme = 0;
  int track_pairs = 0;
  for (size_t k = 0; k < n; ++k) {
    if (seq.frames[k].success && dets[k]) {
      track_nme += landmarks::NormalizedMeanError(seq.frames[k].shape, dets[k]->shape_in_image);
      ++track_pairs;
    }
  }

  // colour segmentation
  double segment_ms = -1, segment_cpu = -1;
  int present = 0;
  if (dets[0]) {
    const cv::Rect box = dets[0]->box & cv::Rect(0, 0, frames[0].bgr.cols, frames[0].bgr.rows);
    const capture::SkinModel model = capture::SkinModel::Learn(frames[0].bgr, box);
    std::optional<cv::Rect> previous = box;
    t0 = Clock::now();
    c0 = CpuMs();
    for (size_t k = 0; k < n; ++k) {
      const capture::FaceMask mask = capture::SegmentFace(frames[k].bgr, model, {}, previous);
      if (mask.face_present) {
        ++present;
        previous = mask.box;
      }
    }
    segment_ms = MsSince(t0) / static_cast<double>(n);
    segment_cpu = (CpuMs() - c0) / static_cast<double>(n);
  }

  std::printf("%-16s %4dx%-4d %5zu | %6.1f %6.1f %6.1f%% | %5.2f %5.2f %6.3f | %5.2f %5.2f %6.1f%% | %5.2f %5.2f %4lld %6.1f%% %6.3f | %5.2f %5.2f %6.1f%%\n",
              clip.filename().string().c_str(), frames[0].bgr.cols, frames[0].bgr.rows, n, detect_ms, detect_cpu,
              100.0 * static_cast<double>(found) / static_cast<double>(n), refit_ms, refit_cpu,
              refits > 0 && found > 1 ? nme_sum / std::max<int64_t>(1, found - 1) : 0.0, near_ms, near_cpu,
              near_calls > 0 ? 100.0 * near_same / near_calls : 0.0, track_ms, track_cpu,
              static_cast<long long>(stats.detections), 100.0 * static_cast<double>(stats.face_found) / static_cast<double>(n),
              track_pairs > 0 ? track_nme / track_pairs : 0.0, segment_ms, segment_cpu,
              100.0 * present / static_cast<double>(n));
  std::fflush(stdout);
}

void BenchSynthetic(int persons, tracking::FaceLandmarkDetector& detector) {
  std::printf("\nsynthetic faces (expcap::samples, 640x480, IOD 100 px, happiness): frame 0 (neutral) and the apex\n");
  std::printf("%-7s %-6s %-6s %-8s %-8s\n", "person", "frame", "found", "NME", "ms");
  int found = 0, total = 0;
  double nme_sum = 0;
  for (int p = 0; p < persons; ++p) {
    const samples::Person person = samples::MakePerson(p, 1000 + static_cast<uint64_t>(p));
    samples::ClipOptions options;
    options.frames = 50;
    const samples::ClipGenerator gen(person, options);
    int apex = 0;
    double best = -1;
    for (int k = 0; k < gen.num_frames(); ++k) {
      const double a = samples::IntensityAt(person, options, gen.TimestampOf(k));
      if (a > best) best = a, apex = k;
    }
    for (int k : {0, apex}) {
      landmarks::Shape truth;
      const cv::Mat bgr = gen.RenderFrame(k, &truth);
      const auto t0 = Clock::now();
      const auto d = detector.DetectLargest(bgr);
      const double ms = MsSince(t0);
      ++total;
      double nme = -1;
      if (d) {
        ++found;
        nme = landmarks::NormalizedMeanError(d->shape_in_image, truth);
        nme_sum += nme;
      }
      std::printf("%-7d %-6d %-6s %-8.4f %-8.1f\n", p, k, d ? "yes" : "no", nme, ms);
    }
  }
  std::printf("synthetic: found %d of %d, mean NME %.4f (IOD-normalised, 59 points)\n", found, total,
              found > 0 ? nme_sum / found : 0.0);

  // The per-frame baseline over whole generated clips with head motion, against the truth.
  std::printf("\nDlibTrackVideo on generated clips (75 frames, head motion 20 px / 8 deg / 8%%, noise 2):\n");
  std::printf("%-7s %-10s %-7s %-5s %-8s %-8s %-8s\n", "person", "expression", "found", "det", "NME", "NME max", "ms/f");
  for (int p = 0; p < persons; ++p) {
    const samples::Person person = samples::MakePerson(p, 2000 + static_cast<uint64_t>(p));
    samples::ClipOptions options;
    options.expression = samples::kAllExpressions[static_cast<size_t>(1 + p % 4)];
    options.head.translation_px = 20;
    options.head.rotation_deg = 8;
    options.head.scale = 0.08;
    options.noise_sigma = 2;
    options.seed = 7 + static_cast<uint64_t>(p);
    const samples::ClipGenerator gen(person, options);
    std::vector<capture::Frame> frames;
    std::vector<landmarks::Shape> truth(static_cast<size_t>(gen.num_frames()));
    for (int k = 0; k < gen.num_frames(); ++k) {
      capture::Frame f;
      f.bgr = gen.RenderFrame(k, &truth[static_cast<size_t>(k)]);
      f.index = k;
      f.timestamp_s = gen.TimestampOf(k);
      frames.push_back(std::move(f));
    }
    capture::SourceInfo info;
    info.path = "generated";
    info.width = options.width;
    info.height = options.height;
    info.fps = options.fps;
    info.frame_count = gen.num_frames();
    MemorySource source(frames, info);
    tracking::DlibTrackStats stats;
    const auto t0 = Clock::now();
    const auto seq = tracking::DlibTrackVideo(source, detector, {}, {}, &stats);
    const double ms = MsSince(t0) / static_cast<double>(frames.size());
    double sum = 0, worst = 0;
    int ok = 0;
    for (size_t k = 0; k < seq.frames.size(); ++k) {
      if (!seq.frames[k].success) continue;
      const double e = landmarks::NormalizedMeanError(seq.frames[k].shape, truth[k]);
      sum += e;
      worst = std::max(worst, e);
      ++ok;
    }
    std::printf("%-7d %-10s %3d/%-3zu %-5lld %-8.4f %-8.4f %-8.2f\n", p,
                std::string(samples::ExpressionName(options.expression)).c_str(), ok, seq.frames.size(),
                static_cast<long long>(stats.detections), ok > 0 ? sum / ok : 0.0, worst, ms);
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<fs::path> clips;
    int64_t max_frames = 300;
    int synthetic = 0;
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--max-frames" && i + 1 < argc) {
        max_frames = std::stoll(argv[++i]);
      } else if (a == "--synthetic" && i + 1 < argc) {
        synthetic = std::stoi(argv[++i]);
      } else if (a == "--help" || a == "-h") {
        std::printf("usage: dlib_bench [VIDEO...] [--max-frames N (-1: all; default 300)] [--synthetic N_PERSONS]\n");
        return 0;
      } else {
        clips.emplace_back(a);
      }
    }
    if (clips.empty() && synthetic == 0) {
      const char* env = std::getenv("EXPCAP_SHARED_DATA");
      const fs::path dir = fs::path(env && *env ? env : "../shared/data") / "videos";
      if (fs::is_directory(dir)) {
        for (const auto& e : fs::directory_iterator(dir)) {
          if (e.path().extension() == ".mp4") clips.push_back(e.path());
        }
      }
      std::sort(clips.begin(), clips.end());
      if (clips.empty()) {
        std::fprintf(stderr, "dlib_bench: no clips given and none in %s\n", dir.string().c_str());
        return 1;
      }
    }
    const auto t_load = Clock::now();
    tracking::FaceLandmarkDetector detector;
    std::printf("model load %.0f ms\n", MsSince(t_load));
    if (!clips.empty()) {
      std::printf("%-16s %-9s %5s | %-21s | %-18s | %-18s | %-32s | %-19s\n", "clip", "size", "frames",
                  "detect+predict", "predict-only", "detect-near", "dlib track", "segment");
      std::printf("%-16s %-9s %5s | %6s %6s %7s | %5s %5s %6s | %5s %5s %6s | %5s %5s %4s %7s %6s | %5s %5s %7s\n", "", "", "",
                  "wall", "cpu", "found", "wall", "cpu", "NME", "wall", "cpu", "same", "wall", "cpu", "det", "found", "NME", "wall",
                  "cpu", "present");
      for (const auto& clip : clips) BenchClip(clip, max_frames, detector);
    }
    if (synthetic > 0) BenchSynthetic(synthetic, detector);
  } catch (const expcap::Error& e) {
    std::fprintf(stderr, "dlib_bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
