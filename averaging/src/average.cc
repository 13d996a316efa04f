#include "expcap/averaging/average.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "expcap/averaging/align.h"
#include "expcap/base/error.h"

namespace expcap::averaging {
namespace {

using landmarks::Shape;

double Rms(const Shape& d) {
  double sum = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) sum += d[i].squaredNorm();
  return std::sqrt(sum / landmarks::kNumPoints);
}

std::string SettingsJson(const AverageOptions& o) {
  return nlohmann::json{{"alignment", TimeAlignmentName(o.alignment)},
                        {"num_frames", o.num_frames},
                        {"dba_iterations", o.dba_iterations},
                        {"dtw_band", o.dtw_band}}
      .dump();
}

double SegmentDuration(const ExpressionSample& s) {
  const auto& f = s.motion.frames;
  return f[static_cast<size_t>(s.segment.offset)].timestamp_s -
         f[static_cast<size_t>(s.segment.onset)].timestamp_s;
}

int ApexOf(const std::vector<Shape>& mean) {
  int apex = 0;
  for (int k = 0; k < static_cast<int>(mean.size()); ++k) {
    if (Rms(mean[static_cast<size_t>(k)]) > Rms(mean[static_cast<size_t>(apex)])) apex = k;
  }
  return apex;
}

}  // namespace

std::string_view TimeAlignmentName(TimeAlignment a) {
  switch (a) {
    case TimeAlignment::kNone: return "none";
    case TimeAlignment::kLinear: return "linear";
    case TimeAlignment::kDtw: return "dtw";
  }
  return "linear";
}

std::optional<TimeAlignment> TimeAlignmentFromName(std::string_view name) {
  for (TimeAlignment a : {TimeAlignment::kNone, TimeAlignment::kLinear, TimeAlignment::kDtw}) {
    if (TimeAlignmentName(a) == name) return a;
  }
  return std::nullopt;
}

void AverageOptions::Check() const {
  // Upper bound: an average is a few seconds of motion; 100000 frames is over an hour at 25 fps
  // and already ~95 MB of displacements, so anything larger is a typo, not a request.
  Require(num_frames >= 2 && num_frames <= kMaxAverageFrames,
          "average options: num_frames must be in [2, " + std::to_string(kMaxAverageFrames) +
              "], got " + std::to_string(num_frames));
  Require(dba_iterations >= 1, "average options: dba_iterations must be >= 1, got " +
                                   std::to_string(dba_iterations));
  Require(std::isfinite(dtw_band) && dtw_band > 0 && dtw_band <= 1,
          "average options: dtw_band must be in (0, 1], got " + std::to_string(dtw_band));
}

ShapeTrack SegmentDisplacements(const normalize::Motion& motion, const normalize::Segment& seg) {
  const int n = motion.num_frames();
  Require(seg.onset >= 0 && seg.offset < n && seg.onset <= seg.offset,
          "segment " + std::to_string(seg.onset) + ".." + std::to_string(seg.offset) +
              " lies outside the motion's frames 0.." + std::to_string(n - 1));
  std::vector<int> valid;
  for (int k = seg.onset; k <= seg.offset; ++k) {
    if (motion.frames[static_cast<size_t>(k)].valid) valid.push_back(k);
  }
  Require(!valid.empty(), "segment " + std::to_string(seg.onset) + ".." +
                              std::to_string(seg.offset) + " has no valid frame");
  ShapeTrack out;
  size_t next = 0;  // first valid frame at or after k
  for (int k = seg.onset; k <= seg.offset; ++k) {
    while (next < valid.size() && valid[next] < k) ++next;
    if (next < valid.size() && valid[next] == k) {
      out.push_back(motion.frames[static_cast<size_t>(k)].displacement);
    } else if (next == 0) {
      out.push_back(motion.frames[static_cast<size_t>(valid.front())].displacement);
    } else if (next == valid.size()) {
      out.push_back(motion.frames[static_cast<size_t>(valid.back())].displacement);
    } else {
      const int a = valid[next - 1], b = valid[next];
      const double w = static_cast<double>(k - a) / (b - a);
      out.push_back(motion.frames[static_cast<size_t>(a)].displacement * (1 - w) +
                    motion.frames[static_cast<size_t>(b)].displacement * w);
    }
  }
  return out;
}

Contributor ContributorOf(const ExpressionSample& s) {
  Contributor c;
  c.person = s.person;
  c.video = s.motion.source.source;
  c.video_sha256 = s.motion.source.source_sha256;
  c.track = s.motion.source_track;
  c.track_sha256 = s.motion.source_track_sha256;
  c.motion = s.motion_file;
  const auto& f = s.motion.frames;
  c.first_frame = f.at(static_cast<size_t>(s.segment.onset)).frame_index;
  c.apex_frame = f.at(static_cast<size_t>(s.segment.apex)).frame_index;
  c.last_frame = f.at(static_cast<size_t>(s.segment.offset)).frame_index;
  c.normalization = std::string(normalize::MethodName(s.motion.method));
  c.tracker = s.motion.source.generator;
  c.tracker_settings = s.motion.source.settings_json;
  return c;
}

Expression AverageExpression(std::span<const ExpressionSample> samples, std::string_view name,
                             const AverageOptions& options, ProgressFn progress) {
  options.Check();
  Require(!samples.empty(), "averaging '" + std::string(name) + "': no recordings given");
  const int frames = options.num_frames;
  const size_t people = samples.size();

  // Step 2 of 6.2 "at the same timing": bring every segment onto `frames` common frames.
  std::vector<ShapeTrack> aligned;
  aligned.reserve(people);
  double duration = 0, fps = 0;
  for (size_t p = 0; p < people; ++p) {
    ShapeTrack track;
    try {
      track = SegmentDisplacements(samples[p].motion, samples[p].segment);
    } catch (const Error& e) {
      throw Error("averaging '" + std::string(name) + "', recording " + std::to_string(p) +
                  " (" + samples[p].person + "): " + e.what());
    }
    if (options.alignment == TimeAlignment::kNone) {
      ShapeTrack held;
      for (int k = 0; k < frames; ++k) {
        held.push_back(track[static_cast<size_t>(std::min<int>(k, static_cast<int>(track.size()) - 1))]);
      }
      aligned.push_back(std::move(held));
    } else {
      aligned.push_back(ResampleLinear(track, frames));
    }
    duration += SegmentDuration(samples[p]);
    fps += samples[p].motion.fps();
    ReportProgress(progress, static_cast<int64_t>(p + 1), static_cast<int64_t>(people));
  }
  duration /= static_cast<double>(people);
  fps /= static_cast<double>(people);
  if (options.alignment == TimeAlignment::kDtw) {
    ShapeTrack initial(static_cast<size_t>(frames), Shape::Zero());
    for (const ShapeTrack& t : aligned) {
      for (int k = 0; k < frames; ++k) initial[static_cast<size_t>(k)] = initial[static_cast<size_t>(k)] + t[static_cast<size_t>(k)];
    }
    for (Shape& s : initial) s = s * (1.0 / static_cast<double>(people));
    aligned = DtwBarycenterAverage(aligned, initial, options.dba_iterations, options.dtw_band).aligned;
  }

  Expression e;
  e.name = std::string(name);
  e.kind = people == 1 ? ExpressionKind::kPersonal : ExpressionKind::kAverage;
  e.alignment = std::string(TimeAlignmentName(options.alignment));
  e.settings_json = SettingsJson(options);
  // Frames keep their real spacing without alignment; otherwise the mean segment spans them.
  e.fps = options.alignment == TimeAlignment::kNone || duration <= 0
              ? fps
              : (frames - 1) / duration;
  e.neutral_in_canonical = Shape::Zero();
  for (const ExpressionSample& s : samples) {
    e.neutral_in_canonical = e.neutral_in_canonical + s.motion.neutral_in_canonical;
    e.contributors.push_back(ContributorOf(s));
  }
  e.neutral_in_canonical = e.neutral_in_canonical * (1.0 / static_cast<double>(people));
  // Step 3 of 6.2: per frame and point, the mean displacement and its spread over people
  // (sample standard deviation, n - 1; zero for one person).
  for (int k = 0; k < frames; ++k) {
    Shape mean = Shape::Zero();
    for (const ShapeTrack& t : aligned) mean = mean + t[static_cast<size_t>(k)];
    mean = mean * (1.0 / static_cast<double>(people));
    Shape sd = Shape::Zero();
    if (people > 1) {
      for (const ShapeTrack& t : aligned) {
        for (int i = 0; i < landmarks::kNumPoints; ++i) {
          const Eigen::Vector2d d = t[static_cast<size_t>(k)][i] - mean[i];
          sd[i] += d.cwiseProduct(d);
        }
      }
      for (int i = 0; i < landmarks::kNumPoints; ++i) {
        sd[i] = (sd[i] / static_cast<double>(people - 1)).cwiseSqrt();
      }
    }
    e.mean_displacement.push_back(mean);
    e.stddev_displacement.push_back(sd);
  }
  e.apex_index = ApexOf(e.mean_displacement);
  e.Check();
  return e;
}

Expression PersonalExpression(const ExpressionSample& sample, std::string_view name,
                              const AverageOptions& options) {
  options.Check();
  const ShapeTrack track = SegmentDisplacements(sample.motion, sample.segment);
  Expression e;
  e.name = std::string(name);
  e.kind = ExpressionKind::kPersonal;
  e.alignment = std::string(TimeAlignmentName(options.alignment));
  e.settings_json = SettingsJson(options);
  e.neutral_in_canonical = sample.motion.neutral_in_canonical;
  e.contributors.push_back(ContributorOf(sample));
  const double duration = SegmentDuration(sample);
  if (options.alignment == TimeAlignment::kNone) {
    e.mean_displacement = track;
    e.fps = sample.motion.fps();
  } else {
    e.mean_displacement = ResampleLinear(track, options.num_frames);
    e.fps = duration > 0 ? (options.num_frames - 1) / duration : sample.motion.fps();
  }
  e.stddev_displacement.assign(e.mean_displacement.size(), Shape::Zero());
  e.apex_index = ApexOf(e.mean_displacement);
  e.Check();
  return e;
}

}  // namespace expcap::averaging
