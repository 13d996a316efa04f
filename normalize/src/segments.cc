#include "expcap/normalize/segments.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "expcap/base/error.h"

namespace expcap::normalize {
namespace {

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const size_t i = static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  return v[i];
}

double MedianOf(std::vector<double> v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

// Replaces NaN runs by linear interpolation between finite neighbours, held at the ends.
std::vector<double> FillGaps(std::vector<double> v) {
  const int n = static_cast<int>(v.size());
  int last = -1;
  for (int k = 0; k < n; ++k) {
    if (!std::isfinite(v[static_cast<size_t>(k)])) continue;
    if (last < 0) {
      for (int g = 0; g < k; ++g) v[static_cast<size_t>(g)] = v[static_cast<size_t>(k)];
    } else {
      for (int g = last + 1; g < k; ++g) {
        const double w = static_cast<double>(g - last) / (k - last);
        v[static_cast<size_t>(g)] =
            (1 - w) * v[static_cast<size_t>(last)] + w * v[static_cast<size_t>(k)];
      }
    }
    last = k;
  }
  if (last >= 0) {
    for (int g = last + 1; g < n; ++g) v[static_cast<size_t>(g)] = v[static_cast<size_t>(last)];
  }
  return v;
}

}  // namespace

void SegmentOptions::Check() const {
  auto finite_nonneg = [](double x) { return std::isfinite(x) && x >= 0; };
  Require(finite_nonneg(smoothing_s),
          "segment options: smoothing_s must be >= 0 seconds, got " + std::to_string(smoothing_s));
  Require(finite_nonneg(low_factor) && finite_nonneg(high_factor) && high_factor >= low_factor,
          "segment options: need 0 <= low_factor <= high_factor, got " +
              std::to_string(low_factor) + " and " + std::to_string(high_factor));
  Require(std::isfinite(min_peak) && min_peak > 0,
          "segment options: min_peak must be > 0, got " + std::to_string(min_peak));
  Require(std::isfinite(low_fraction_of_peak) && low_fraction_of_peak >= 0 &&
              low_fraction_of_peak < 1,
          "segment options: low_fraction_of_peak must be in [0, 1), got " +
              std::to_string(low_fraction_of_peak));
  Require(finite_nonneg(min_duration_s), "segment options: min_duration_s must be >= 0, got " +
                                             std::to_string(min_duration_s));
  Require(finite_nonneg(merge_gap_s),
          "segment options: merge_gap_s must be >= 0, got " + std::to_string(merge_gap_s));
}

std::vector<double> MotionMagnitude(const Motion& motion) {
  std::vector<double> m(motion.frames.size(), std::numeric_limits<double>::quiet_NaN());
  for (size_t k = 0; k < motion.frames.size(); ++k) {
    const MotionFrame& f = motion.frames[k];
    if (!f.valid) continue;
    double sum = 0;
    for (int i = 0; i < landmarks::kNumPoints; ++i) sum += f.displacement[i].squaredNorm();
    m[k] = std::sqrt(sum / landmarks::kNumPoints);
  }
  return m;
}

std::vector<double> SmoothedMagnitude(const Motion& motion, const SegmentOptions& options) {
  options.Check();
  const std::vector<double> raw = MotionMagnitude(motion);
  Require(std::any_of(raw.begin(), raw.end(), [](double x) { return std::isfinite(x); }),
          "motion has no valid frame");
  const double sigma = options.smoothing_s * motion.fps();  // frames
  if (sigma < 1e-3) return FillGaps(raw);
  // The displacement vectors are smoothed before taking the norm: the norm of noisy vectors is
  // biased upwards by the noise, and averaging first removes most of that bias.
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  const int n = static_cast<int>(raw.size());
  std::vector<double> out(raw.size(), std::numeric_limits<double>::quiet_NaN());
  for (int k = 0; k < n; ++k) {
    landmarks::Shape sum = landmarks::Shape::Zero();
    double wsum = 0;
    for (int d = -radius; d <= radius; ++d) {
      const int j = k + d;
      if (j < 0 || j >= n || !motion.frames[static_cast<size_t>(j)].valid) continue;
      const double w = std::exp(-0.5 * d * d / (sigma * sigma));
      sum = sum + motion.frames[static_cast<size_t>(j)].displacement * w;
      wsum += w;
    }
    if (wsum <= 0) continue;  // no valid frame nearby: filled below
    double sq = 0;
    for (int i = 0; i < landmarks::kNumPoints; ++i) sq += (sum[i] / wsum).squaredNorm();
    out[static_cast<size_t>(k)] = std::sqrt(sq / landmarks::kNumPoints);
  }
  return FillGaps(std::move(out));
}

std::vector<Segment> FindSegments(const Motion& motion, const SegmentOptions& options) {
  const std::vector<double> m = SmoothedMagnitude(motion, options);
  const int n = static_cast<int>(m.size());
  if (n < 2) return {};
  const double fps = motion.fps();
  // Noise of the smoothed magnitude: the robust spread of the raw magnitude's frame-to-frame
  // steps (1.4826 * MAD / sqrt 2 estimates the per-frame standard deviation of white noise; slow
  // expression changes barely move the median step), reduced by what a Gaussian of sigma frames
  // does to white noise (1 / sqrt(2 sqrt(pi) sigma)).
  const std::vector<double> raw = FillGaps(MotionMagnitude(motion));
  std::vector<double> steps;
  for (int k = 1; k < n; ++k) {
    steps.push_back(std::abs(raw[static_cast<size_t>(k)] - raw[static_cast<size_t>(k - 1)]));
  }
  const double sigma = options.smoothing_s * fps;
  const double attenuation =
      sigma > 0.5 ? 1.0 / std::sqrt(2.0 * std::sqrt(std::numbers::pi) * sigma) : 1.0;
  const double noise = 1.4826 * MedianOf(steps) / std::sqrt(2.0) * attenuation;
  const double floor = Percentile(m, 0.2);
  const double high = floor + std::max(options.high_factor * noise, options.min_peak);
  const double low = floor + options.low_factor * noise;
  const int merge_gap = static_cast<int>(std::lround(options.merge_gap_s * fps));
  const int min_frames = std::max(2, static_cast<int>(std::lround(options.min_duration_s * fps)));

  // Runs above the low threshold, merged across short dips, kept if they reach the high one.
  struct Run {
    int first, last;
  };
  std::vector<Run> runs;
  for (int k = 0; k < n; ++k) {
    if (m[static_cast<size_t>(k)] <= low) continue;
    int e = k;
    while (e + 1 < n && m[static_cast<size_t>(e + 1)] > low) ++e;
    if (!runs.empty() && k - runs.back().last - 1 <= merge_gap) {
      runs.back().last = e;
    } else {
      runs.push_back({k, e});
    }
    k = e;
  }
  std::vector<Segment> segments;
  for (const Run& r : runs) {
    int run_apex = r.first;
    for (int k = r.first; k <= r.last; ++k) {
      if (m[static_cast<size_t>(k)] > m[static_cast<size_t>(run_apex)]) run_apex = k;
    }
    const double run_peak = m[static_cast<size_t>(run_apex)];
    if (run_peak < high) continue;
    // Onset and offset where the magnitude falls to a fraction of the run's peak above the
    // floor (scale-invariant, so people with stronger or weaker expressions are cut at the same
    // phase), or to the noise threshold when that is higher. Inside a run that several
    // expressions share, the parts above this cut become separate segments; the frames just
    // outside each part are its onset and offset (the last calm frames).
    const double cut = std::max(low, floor + options.low_fraction_of_peak * (run_peak - floor));
    std::vector<Run> parts;
    for (int k = r.first; k <= r.last; ++k) {
      if (m[static_cast<size_t>(k)] <= cut) continue;
      int e = k;
      while (e + 1 <= r.last && m[static_cast<size_t>(e + 1)] > cut) ++e;
      if (!parts.empty() && k - parts.back().last - 1 <= merge_gap) {
        parts.back().last = e;
      } else {
        parts.push_back({k, e});
      }
      k = e;
    }
    for (const Run& part : parts) {
      int apex = part.first;
      for (int k = part.first; k <= part.last; ++k) {
        if (m[static_cast<size_t>(k)] > m[static_cast<size_t>(apex)]) apex = k;
      }
      const double peak = m[static_cast<size_t>(apex)];
      if (peak < high) continue;
      const int first = std::max(0, part.first - 1);
      const int last = std::min(n - 1, part.last + 1);
      if (last - first + 1 < min_frames) continue;
      segments.push_back({first, apex, last, peak});
    }
  }
  return segments;
}

Segment SegmentFromRange(const Motion& motion, int first, int last,
                         const SegmentOptions& options) {
  const int n = motion.num_frames();
  Require(first >= 0 && last < n && first < last,
          "segment range " + std::to_string(first) + ".." + std::to_string(last) +
              " is empty or outside the motion's frames 0.." + std::to_string(n - 1));
  int valid = 0;
  for (int k = first; k <= last; ++k) valid += motion.frames[static_cast<size_t>(k)].valid;
  Require(valid >= 2, "segment range " + std::to_string(first) + ".." + std::to_string(last) +
                          " has fewer than 2 valid frames");
  const std::vector<double> m = SmoothedMagnitude(motion, options);
  int apex = first;
  for (int k = first; k <= last; ++k) {
    if (m[static_cast<size_t>(k)] > m[static_cast<size_t>(apex)]) apex = k;
  }
  return {first, apex, last, m[static_cast<size_t>(apex)]};
}

}  // namespace expcap::normalize
