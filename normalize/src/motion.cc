#include "expcap/normalize/motion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "expcap/base/error.h"

namespace expcap::normalize {
namespace {

using landmarks::Shape;
using landmarks::ShapeSequence;

constexpr double kDefaultFps = 25.0;

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

// Frames per second: the stated rate, else the median timestamp step, else 25.
template <typename Frames>
double FpsOf(double stated_fps, const Frames& frames) {
  if (stated_fps > 0 && std::isfinite(stated_fps)) return stated_fps;
  std::vector<double> steps;
  for (size_t k = 1; k < frames.size(); ++k) {
    const double dt = frames[k].timestamp_s - frames[k - 1].timestamp_s;
    if (dt > 0 && std::isfinite(dt)) steps.push_back(dt);
  }
  const double step = Median(steps);
  return std::isfinite(step) && step > 0 ? 1.0 / step : kDefaultFps;
}

std::string FrameName(const ShapeSequence& track, size_t k) {
  return "frame " + std::to_string(track.frames[k].frame_index) + " (record " +
         std::to_string(k) + ")";
}

void CheckTrack(const ShapeSequence& track) {
  Require(track.meta.coordinate_frame == "image",
          "track: expected points in image coordinates, got coordinate frame '" +
              track.meta.coordinate_frame + "'");
  Require(!track.frames.empty(), "track: has no frames");
  bool any = false;
  for (size_t k = 0; k < track.frames.size(); ++k) {
    const landmarks::FrameRecord& f = track.frames[k];
    if (!f.success) continue;
    any = true;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      Require(std::isfinite(f.shape[i].x()) && std::isfinite(f.shape[i].y()),
              "track: " + FrameName(track, k) + " is marked successful but point " +
                  std::to_string(i) + " is not finite");
    }
  }
  Require(any, "track: no frame was tracked successfully (all success=0)");
}

// The calmest stretch (NeutralRule::kAuto): see NeutralOptions.
int FindCalmestFrame(const ShapeSequence& track, const NeutralOptions& options) {
  const size_t n = track.frames.size();
  // Shapes in their own triangle-normalised frame: comparable across head motion.
  std::vector<Shape> canonical(n);
  std::vector<bool> valid(n, false);
  std::vector<double> xs[landmarks::kNumPoints], ys[landmarks::kNumPoints];
  for (size_t k = 0; k < n; ++k) {
    if (!track.frames[k].success) continue;
    try {
      canonical[k] = landmarks::Apply(TriangleCanonicalFromImage(track.frames[k].shape),
                                      track.frames[k].shape);
    } catch (const Error& e) {
      throw Error("track: " + FrameName(track, k) + ": " + e.what());
    }
    valid[k] = true;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      xs[i].push_back(canonical[k][i].x());
      ys[i].push_back(canonical[k][i].y());
    }
  }
  Shape median;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    median[i] = Eigen::Vector2d(Median(xs[i]), Median(ys[i]));
  }
  // Longest run of valid frames bounds the window.
  size_t longest = 0, run = 0;
  for (size_t k = 0; k < n; ++k) {
    run = valid[k] ? run + 1 : 0;
    longest = std::max(longest, run);
  }
  const double fps = FpsOf(track.meta.fps, track.frames);
  const size_t window =
      std::clamp<size_t>(static_cast<size_t>(std::lround(options.window_s * fps)), 1, longest);

  struct Candidate {
    size_t start;
    double energy;
    double distance_to_median;
    Shape mean;
  };
  std::vector<Candidate> candidates;
  for (size_t s = 0; s + window <= n; ++s) {
    bool all_valid = true;
    for (size_t k = s; k < s + window && all_valid; ++k) all_valid = valid[k];
    if (!all_valid) continue;
    Shape mean = Shape::Zero();
    for (size_t k = s; k < s + window; ++k) mean = mean + canonical[k];
    mean = mean * (1.0 / static_cast<double>(window));
    double energy = 0;  // mean squared deviation from the window mean, summed over points
    for (size_t k = s; k < s + window; ++k) {
      for (int i = 0; i < landmarks::kNumPoints; ++i) {
        energy += (canonical[k][i] - mean[i]).squaredNorm();
      }
    }
    energy /= static_cast<double>(window);
    double d = 0;
    for (int i = 0; i < landmarks::kNumPoints; ++i) d += (mean[i] - median[i]).squaredNorm();
    candidates.push_back({s, energy, d, mean});
  }
  double min_energy = std::numeric_limits<double>::infinity();
  for (const Candidate& c : candidates) min_energy = std::min(min_energy, c.energy);
  const Candidate* best = nullptr;
  for (const Candidate& c : candidates) {
    if (c.energy > options.calm_tolerance * min_energy + 1e-15) continue;
    if (best == nullptr || c.distance_to_median < best->distance_to_median) best = &c;
  }
  // best exists: the longest valid run holds at least one full window.
  size_t chosen = best->start;
  double chosen_d = std::numeric_limits<double>::infinity();
  for (size_t k = best->start; k < best->start + window; ++k) {
    double d = 0;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      d += (canonical[k][i] - best->mean[i]).squaredNorm();
    }
    if (d < chosen_d) {
      chosen_d = d;
      chosen = k;
    }
  }
  return static_cast<int>(chosen);
}

}  // namespace

std::string_view NeutralRuleName(NeutralRule rule) {
  switch (rule) {
    case NeutralRule::kFirstFrame: return "first";
    case NeutralRule::kFrame: return "frame";
    case NeutralRule::kAuto: return "auto";
  }
  return "first";
}

std::optional<NeutralRule> NeutralRuleFromName(std::string_view name) {
  for (NeutralRule r : {NeutralRule::kFirstFrame, NeutralRule::kFrame, NeutralRule::kAuto}) {
    if (NeutralRuleName(r) == name) return r;
  }
  return std::nullopt;
}

void NeutralOptions::Check() const {
  Require(frame >= 0, "neutral options: frame must be >= 0, got " + std::to_string(frame));
  Require(std::isfinite(window_s) && window_s > 0,
          "neutral options: window_s must be > 0 seconds, got " + std::to_string(window_s));
  Require(std::isfinite(calm_tolerance) && calm_tolerance >= 1,
          "neutral options: calm_tolerance must be >= 1, got " + std::to_string(calm_tolerance));
}

void MotionOptions::Check() const {
  normalize.Check();
  neutral.Check();
  Require(std::isfinite(max_gap_s) && max_gap_s >= 0,
          "motion options: max_gap_s must be >= 0 seconds, got " + std::to_string(max_gap_s));
}

double Motion::fps() const { return FpsOf(source.fps, frames); }

Shape Motion::ShapeInCanonical(int k) const {
  return neutral_in_canonical + frames.at(static_cast<size_t>(k)).displacement;
}

int FindNeutralFrame(const ShapeSequence& track_in_image, const NeutralOptions& options) {
  options.Check();
  CheckTrack(track_in_image);
  const auto& frames = track_in_image.frames;
  switch (options.rule) {
    case NeutralRule::kFirstFrame:
      for (size_t k = 0; k < frames.size(); ++k) {
        if (frames[k].success) return static_cast<int>(k);
      }
      break;
    case NeutralRule::kFrame:
      for (size_t k = 0; k < frames.size(); ++k) {
        if (frames[k].frame_index != options.frame) continue;
        Require(frames[k].success, "neutral frame " + std::to_string(options.frame) +
                                       " was not tracked (success=0); choose another frame");
        return static_cast<int>(k);
      }
      throw Error("neutral frame " + std::to_string(options.frame) +
                  " is not in the track (frames " + std::to_string(frames.front().frame_index) +
                  ".." + std::to_string(frames.back().frame_index) + ")");
    case NeutralRule::kAuto:
      return FindCalmestFrame(track_in_image, options);
  }
  throw Error("track: no successful frame");
}

void InterpolateGaps(Motion& motion, int max_gap_frames) {
  const int n = motion.num_frames();
  int last_valid = -1;
  for (int k = 0; k < n; ++k) {
    if (!motion.frames[static_cast<size_t>(k)].valid) continue;
    const int gap = k - last_valid - 1;
    if (last_valid >= 0 && gap > 0 && gap <= max_gap_frames) {
      const MotionFrame& a = motion.frames[static_cast<size_t>(last_valid)];
      const MotionFrame& b = motion.frames[static_cast<size_t>(k)];
      const double span = b.timestamp_s - a.timestamp_s;
      for (int g = last_valid + 1; g < k; ++g) {
        MotionFrame& f = motion.frames[static_cast<size_t>(g)];
        // Weight by time when timestamps are usable, by frame count otherwise.
        const double w = span > 0 ? (f.timestamp_s - a.timestamp_s) / span
                                  : static_cast<double>(g - last_valid) / (k - last_valid);
        f.displacement = a.displacement * (1.0 - w) + b.displacement * w;
        f.valid = true;
        f.interpolated = true;
      }
    }
    last_valid = k;
  }
}

Motion ComputeMotion(const ShapeSequence& track_in_image, const MotionOptions& options,
                     ProgressFn progress) {
  options.Check();
  CheckTrack(track_in_image);
  const int neutral = FindNeutralFrame(track_in_image, options.neutral);
  const auto& frames = track_in_image.frames;
  const Normalizer normalizer(frames[static_cast<size_t>(neutral)].shape, options.normalize);

  Motion motion;
  motion.method = options.normalize.method;
  motion.normalize_options = options.normalize;
  motion.neutral_rule = options.neutral.rule;
  motion.neutral_index = neutral;
  motion.neutral_in_canonical = normalizer.neutral_in_canonical();
  motion.source = track_in_image.meta;
  motion.frames.resize(frames.size());
  const int64_t total = static_cast<int64_t>(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    const landmarks::FrameRecord& in = frames[k];
    MotionFrame& out = motion.frames[k];
    out.frame_index = in.frame_index;
    out.timestamp_s = in.timestamp_s;
    if (in.success) {
      try {
        out.canonical_from_image = normalizer.CanonicalFromImage(in.shape);
      } catch (const Error& e) {
        throw Error("track: " + FrameName(track_in_image, k) + ": " + e.what());
      }
      out.displacement =
          landmarks::Apply(out.canonical_from_image, in.shape) - motion.neutral_in_canonical;
      out.valid = true;
    }
    if ((k + 1) % 64 == 0 || k + 1 == frames.size()) {
      ReportProgress(progress, static_cast<int64_t>(k + 1), total);
    }
  }
  if (options.interpolate_invalid) {
    InterpolateGaps(motion,
                    static_cast<int>(std::floor(options.max_gap_s * motion.fps() + 1e-9)));
  }
  return motion;
}

}  // namespace expcap::normalize
