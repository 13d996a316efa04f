#include "expcap/averaging/align.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "expcap/base/error.h"

namespace expcap::averaging {
namespace {

using landmarks::Shape;

double SquaredDistance(const Shape& a, const Shape& b) {
  double d = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) d += (a[i] - b[i]).squaredNorm();
  return d;
}

// The track divided by its largest per-frame RMS displacement (unchanged if that is zero).
ShapeTrack ScaledToUnitPeak(const ShapeTrack& track) {
  double peak = 0;
  for (const Shape& s : track) peak = std::max(peak, std::sqrt(SquaredDistance(s, Shape::Zero())));
  if (peak <= 0) return track;
  ShapeTrack out;
  out.reserve(track.size());
  for (const Shape& s : track) out.push_back(s * (1.0 / peak));
  return out;
}

}  // namespace

ShapeTrack ResampleLinear(std::span<const Shape> track, int num_frames) {
  Require(!track.empty(), "resampling: the track has no frames");
  Require(num_frames >= 1, "resampling: num_frames must be >= 1, got " + std::to_string(num_frames));
  ShapeTrack out;
  out.reserve(static_cast<size_t>(num_frames));
  const int n = static_cast<int>(track.size());
  for (int k = 0; k < num_frames; ++k) {
    if (n == 1 || num_frames == 1) {
      out.push_back(track[0]);
      continue;
    }
    const double u = static_cast<double>(k) * (n - 1) / (num_frames - 1);
    const int i = std::min(static_cast<int>(std::floor(u)), n - 2);
    const double w = u - i;
    out.push_back(track[static_cast<size_t>(i)] * (1 - w) + track[static_cast<size_t>(i + 1)] * w);
  }
  return out;
}

std::vector<std::pair<int, int>> DtwPath(std::span<const Shape> a, std::span<const Shape> b,
                                         double band) {
  Require(!a.empty() && !b.empty(), "DTW: both tracks need at least one frame");
  Require(std::isfinite(band) && band > 0 && band <= 1,
          "DTW: band must be in (0, 1], got " + std::to_string(band));
  const int n = static_cast<int>(a.size()), m = static_cast<int>(b.size());
  const double inf = std::numeric_limits<double>::infinity();
  // Sakoe-Chiba band around the diagonal in normalised time; never narrower than one step so a
  // path always exists.
  auto inside = [&](int i, int j) {
    const double ti = n > 1 ? static_cast<double>(i) / (n - 1) : 0.0;
    const double tj = m > 1 ? static_cast<double>(j) / (m - 1) : 0.0;
    const double slack = 1.0 / std::max(1, std::min(n, m) - 1);
    return std::abs(ti - tj) <= band + slack;
  };
  std::vector<double> cost(static_cast<size_t>(n) * m, inf);
  auto at = [&](int i, int j) -> double& { return cost[static_cast<size_t>(i) * m + j]; };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      if (!inside(i, j)) continue;
      const double d = SquaredDistance(a[static_cast<size_t>(i)], b[static_cast<size_t>(j)]);
      if (i == 0 && j == 0) {
        at(i, j) = d;
        continue;
      }
      double best = inf;
      if (i > 0) best = std::min(best, at(i - 1, j));
      if (j > 0) best = std::min(best, at(i, j - 1));
      if (i > 0 && j > 0) best = std::min(best, at(i - 1, j - 1));
      at(i, j) = d + best;
    }
  }
  std::vector<std::pair<int, int>> path;
  int i = n - 1, j = m - 1;
  path.emplace_back(i, j);
  while (i > 0 || j > 0) {
    // Prefer the diagonal on ties, so equal tracks align frame to frame.
    double best = inf;
    int bi = i, bj = j;
    if (i > 0 && j > 0 && at(i - 1, j - 1) <= best) { best = at(i - 1, j - 1); bi = i - 1; bj = j - 1; }
    if (i > 0 && at(i - 1, j) < best) { best = at(i - 1, j); bi = i - 1; bj = j; }
    if (j > 0 && at(i, j - 1) < best) { best = at(i, j - 1); bi = i; bj = j - 1; }
    i = bi;
    j = bj;
    path.emplace_back(i, j);
  }
  std::reverse(path.begin(), path.end());
  return path;
}

DbaResult DtwBarycenterAverage(std::span<const ShapeTrack> tracks, const ShapeTrack& initial,
                               int iterations, double band) {
  Require(!tracks.empty(), "DTW barycentre averaging: no tracks");
  Require(!initial.empty(), "DTW barycentre averaging: empty initial average");
  Require(iterations >= 1, "DTW barycentre averaging: iterations must be >= 1");
  const size_t r = initial.size();
  DbaResult result;
  result.average = initial;
  // People express with different strength (6.3: gains); DTW on raw displacements would pair a
  // strong person's mid-rise with a weak person's apex. The paths are therefore computed on
  // tracks scaled to unit peak magnitude, while the averaging uses the real displacements.
  std::vector<ShapeTrack> unit(tracks.size());
  for (size_t t = 0; t < tracks.size(); ++t) unit[t] = ScaledToUnitPeak(tracks[t]);
  for (int it = 0; it < iterations; ++it) {
    const ShapeTrack unit_average = ScaledToUnitPeak(result.average);
    result.aligned.assign(tracks.size(), ShapeTrack(r, Shape::Zero()));
    for (size_t t = 0; t < tracks.size(); ++t) {
      std::vector<int> count(r, 0);
      for (const auto& [i, j] : DtwPath(unit[t], unit_average, band)) {
        result.aligned[t][static_cast<size_t>(j)] =
            result.aligned[t][static_cast<size_t>(j)] + tracks[t][static_cast<size_t>(i)];
        ++count[static_cast<size_t>(j)];
      }
      // Every reference frame is on the path (it is continuous), so count >= 1.
      for (size_t j = 0; j < r; ++j) {
        result.aligned[t][j] = result.aligned[t][j] * (1.0 / count[j]);
      }
    }
    // Each person weighs the same, however many of their frames DTW assigned to a reference frame.
    double change = 0;
    for (size_t j = 0; j < r; ++j) {
      Shape mean = Shape::Zero();
      for (const ShapeTrack& a : result.aligned) mean = mean + a[j];
      mean = mean * (1.0 / static_cast<double>(tracks.size()));
      change = std::max(change, SquaredDistance(mean, result.average[j]));
      result.average[j] = mean;
    }
    if (change < 1e-20) break;
  }
  return result;
}

}  // namespace expcap::averaging
