#include "expcap/landmarks/compare.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>

#include "expcap/base/error.h"

namespace expcap::landmarks {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

int64_t EffectiveIndex(const ShapeSequence& seq, const FrameRecord& f) {
  return seq.frames.size() == 1 ? 0 : f.frame_index;
}

double MeanOrNaN(double sum, int64_t n) { return n > 0 ? sum / static_cast<double>(n) : kNaN; }

}  // namespace

void CompareOptions::Check() const {
  Require(std::isfinite(threshold) && threshold > 0.0,
          "compare: threshold must be a positive fraction of the IOD, got " +
              std::to_string(threshold));
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(q, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  const double t = pos - static_cast<double>(lo);
  return values[lo] + t * (values[hi] - values[lo]);
}

CompareResult CompareSequences(const ShapeSequence& track, const ShapeSequence& reference,
                               const CompareOptions& options) {
  options.Check();
  Require(!reference.frames.empty(), "compare: the reference has no frames");
  Require(!track.frames.empty(), "compare: the track has no frames");

  std::unordered_map<int64_t, const FrameRecord*> track_by_index;
  for (const FrameRecord& f : track.frames) track_by_index[EffectiveIndex(track, f)] = &f;

  CompareResult r;
  r.threshold = options.threshold;
  std::vector<double> nmes;
  std::array<double, kNumParts> part_sum{};
  int64_t over = 0;
  int64_t matched_any = 0;
  std::unordered_map<int64_t, bool> reference_indices;
  for (const FrameRecord& ref : reference.frames) {
    const int64_t index = EffectiveIndex(reference, ref);
    reference_indices[index] = true;
    const auto it = track_by_index.find(index);
    if (it != track_by_index.end()) ++matched_any;
    if (!ref.success) {
      ++r.reference_failures;
      continue;
    }
    FrameError fe;
    fe.frame_index = index;
    fe.timestamp_s = ref.timestamp_s;
    const double iod = ref.shape.InterOcularDistance();
    Require(std::isfinite(iod) && iod > 0.0,
            "compare: reference frame " + std::to_string(index) +
                ": outer eye corners (points " + std::to_string(kInterOcularA) + ", " +
                std::to_string(kInterOcularB) + ") coincide or are not finite, cannot normalise");
    const FrameRecord* t = it == track_by_index.end() ? nullptr : it->second;
    if (t == nullptr || !t->success || !t->shape.AllFinite()) {
      fe.track_failed = true;
      fe.track_missing = t == nullptr;
      fe.nme = kNaN;
      fe.part_nme.fill(kNaN);
      ++r.track_failures;
      if (fe.track_missing) ++r.track_missing;
    } else {
      double sum = 0.0;
      for (int i = 0; i < kNumPoints; ++i) sum += (t->shape[i] - ref.shape[i]).norm();
      fe.nme = sum / kNumPoints / iod;
      for (Part p : kAllParts) {
        const auto idx = PartPoints(p);
        double part = 0.0;
        for (int i : idx) part += (t->shape[i] - ref.shape[i]).norm();
        const double v = part / static_cast<double>(idx.size()) / iod;
        fe.part_nme[static_cast<size_t>(p)] = v;
        part_sum[static_cast<size_t>(p)] += v;
      }
      nmes.push_back(fe.nme);
      ++r.frames_compared;
      if (fe.nme > options.threshold) ++over;
      if (r.worst_frame_index < 0 || fe.nme > r.worst_nme) {
        r.worst_frame_index = index;
        r.worst_nme = fe.nme;
      }
    }
    r.frames.push_back(fe);
  }
  for (const FrameRecord& f : track.frames) {
    if (!reference_indices.count(EffectiveIndex(track, f))) ++r.track_unmatched;
  }

  Require(matched_any > 0,
          "compare: no frame index is in both files (track frames " +
              std::to_string(EffectiveIndex(track, track.frames.front())) + ".." +
              std::to_string(EffectiveIndex(track, track.frames.back())) + ", reference frames " +
              std::to_string(EffectiveIndex(reference, reference.frames.front())) + ".." +
              std::to_string(EffectiveIndex(reference, reference.frames.back())) + ")");
  r.frames_evaluated = r.frames_compared + r.track_failures;
  Require(r.frames_evaluated > 0,
          "compare: the reference has no successful frame (" +
              std::to_string(reference.frames.size()) + " frames, all success=0)");

  double total = 0.0;
  for (double v : nmes) total += v;
  r.mean_nme = MeanOrNaN(total, r.frames_compared);
  r.median_nme = Percentile(nmes, 50.0);
  r.p95_nme = Percentile(nmes, 95.0);
  if (r.worst_frame_index < 0) r.worst_nme = kNaN;
  for (size_t p = 0; p < part_sum.size(); ++p) {
    r.part_mean_nme[p] = MeanOrNaN(part_sum[p], r.frames_compared);
  }
  r.fraction_over_threshold =
      static_cast<double>(over + r.track_failures) / static_cast<double>(r.frames_evaluated);
  return r;
}

}  // namespace expcap::landmarks
