#include "expcap/library/ingest.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "expcap/base/sha256.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "expcap/landmarks/formats.h"
#include "expcap/normalize/segments.h"
#include "time_util.h"

namespace expcap::library {
namespace {

std::string ReadText(const std::filesystem::path& path) {
  return ReadFileText(path, "a motion or expression file");
}

bool IsMotionJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  return j.is_object() && j.contains("format") && j["format"].is_string() &&
         j["format"].get<std::string>() == normalize::kMotionFormat;
}

std::string NormalizeOptionsJson(const normalize::NormalizeOptions& o) {
  nlohmann::json j;
  j["method"] = std::string(normalize::MethodName(o.method));
  j["stable_points"] = o.stable_points;
  j["huber_scale"] = o.huber_scale;
  j["max_iterations"] = o.max_iterations;
  return j.dump();
}

std::string AbsolutePath(const std::filesystem::path& p) {
  std::error_code ec;
  const auto abs = std::filesystem::absolute(p, ec);
  return ec ? p.string() : abs.lexically_normal().string();
}

// Index into motion.frames of the first frame with frame_index >= a, and of the last <= b.
std::pair<int, int> RangeToIndices(const normalize::Motion& motion, int64_t a, int64_t b,
                                   const std::string& origin) {
  int first = -1, last = -1;
  for (int k = 0; k < motion.num_frames(); ++k) {
    const int64_t f = motion.frames[static_cast<size_t>(k)].frame_index;
    if (f >= a && f <= b) {
      if (first < 0) first = k;
      last = k;
    }
  }
  Require(first >= 0, origin + ": no frame in --frames " + std::to_string(a) + ":" +
                          std::to_string(b) + " (the file holds frames " +
                          std::to_string(motion.frames.front().frame_index) + ".." +
                          std::to_string(motion.frames.back().frame_index) + ")");
  return {first, last};
}

}  // namespace

normalize::MotionOptions IngestOptions::DefaultMotionOptions() {
  normalize::MotionOptions o;
  o.interpolate_invalid = true;  // a tracker's brief dropout should not lose the expression
  return o;
}

void IngestOptions::Check() const {
  Require(!expression.empty(), "--expression: must not be empty");
  Require(!person.empty(), "--person: must not be empty");
  if (frames) {
    Require(frames->first >= 0 && frames->second >= frames->first,
            "--frames: expected A:B with 0 <= A <= B, got " + std::to_string(frames->first) + ":" +
                std::to_string(frames->second));
  }
  motion.Check();
}

Entry EntryFromMotion(const normalize::Motion& motion, const normalize::Segment& segment,
                      const IngestOptions& options, const std::string& input,
                      const std::string& input_sha256, const std::string& input_kind) {
  const averaging::ShapeTrack disp = averaging::SegmentDisplacements(motion, segment);
  Entry e;
  e.expression = options.expression;
  e.person = options.person;
  e.fps = motion.fps();
  e.apex_index = segment.apex - segment.onset;
  e.neutral_in_canonical = motion.neutral_in_canonical;
  e.displacement = disp;
  for (int k = segment.onset; k <= segment.offset; ++k) {
    e.frame_indices.push_back(motion.frames[static_cast<size_t>(k)].frame_index);
    e.timestamps_s.push_back(motion.frames[static_cast<size_t>(k)].timestamp_s);
  }
  EntryProvenance& p = e.provenance;
  p.video = motion.source.source;
  p.video_sha256 = motion.source.source_sha256;
  std::error_code ec;
  if (p.video_sha256.empty() && !p.video.empty() && std::filesystem::is_regular_file(p.video, ec)) {
    p.video_sha256 = Sha256FileHex(p.video);
  }
  p.video_fps = motion.source.fps;
  p.video_width = motion.source.width;
  p.video_height = motion.source.height;
  p.track = motion.source_track;
  p.track_sha256 = motion.source_track_sha256;
  p.tracker = motion.source.generator;
  p.tracker_settings = motion.source.settings_json;
  p.input = input;
  p.input_sha256 = input_sha256;
  p.input_kind = input_kind;
  p.first_frame = e.frame_indices.front();
  p.last_frame = e.frame_indices.back();
  p.apex_frame = e.frame_indices[static_cast<size_t>(e.apex_index)];
  p.neutral_frame = motion.frames[static_cast<size_t>(motion.neutral_index)].frame_index;
  p.normalization = std::string(normalize::MethodName(motion.method));
  p.normalization_json = NormalizeOptionsJson(motion.normalize_options);
  p.neutral_rule = std::string(normalize::NeutralRuleName(motion.neutral_rule));
  p.expcap_version = internal::ExpcapVersion();
  p.created_at = internal::NowUtcIso8601();
  e.Check();
  return e;
}

Entry EntryFromFile(const std::filesystem::path& path, const IngestOptions& options,
                    ProgressFn progress) {
  options.Check();
  const std::string origin = path.string();
  std::error_code ec;
  Require(std::filesystem::is_regular_file(path, ec), origin + ": no such file");
  const std::string sha = Sha256FileHex(path);
  const std::string input = AbsolutePath(path);
  normalize::Motion motion;
  std::string kind;
  const std::string ext = path.extension().string();
  if (ext == ".json" && IsMotionJson(ReadText(path))) {
    Require(options.motion.neutral.rule == normalize::NeutralRule::kFirstFrame,
            origin + ": is a motion file, whose neutral face is fixed already; drop --neutral");
    motion = normalize::ReadMotionJson(path);
    kind = "motion";
  } else {
    landmarks::ShapeSequence track = landmarks::ReadAnyPoints(path);
    try {
      motion = normalize::ComputeMotion(track, options.motion, progress);
    } catch (const Error& e) {
      throw Error(origin + ": " + e.what());
    }
    motion.source_track = input;
    motion.source_track_sha256 = sha;
    kind = "track";
  }
  if (options.video) {
    Require(std::filesystem::is_regular_file(options.video->path, ec),
            "--video: " + options.video->path.string() + ": no such file");
    motion.source.source = AbsolutePath(options.video->path);
    motion.source.source_sha256 = Sha256FileHex(options.video->path);
    motion.source.fps = options.video->fps;
    motion.source.width = options.video->width;
    motion.source.height = options.video->height;
  }
  Require(motion.num_frames() >= 2,
          origin + ": holds " + std::to_string(motion.num_frames()) +
              " frame(s); an expression needs at least two (neutral and apex)");
  int first = 0, last = motion.num_frames() - 1;
  if (options.frames) {
    std::tie(first, last) = RangeToIndices(motion, options.frames->first, options.frames->second, origin);
  }
  normalize::Segment segment;
  try {
    segment = normalize::SegmentFromRange(motion, first, last);
  } catch (const Error& e) {
    throw Error(origin + ": " + e.what());
  }
  return EntryFromMotion(motion, segment, options, input, sha, kind);
}

averaging::ExpressionSample SampleOf(const Entry& entry) {
  entry.Check();
  averaging::ExpressionSample s;
  normalize::Motion& m = s.motion;
  const EntryProvenance& p = entry.provenance;
  m.method = normalize::MethodFromName(p.normalization).value_or(normalize::Method::kTriangle);
  m.normalize_options.method = m.method;
  m.neutral_rule = normalize::NeutralRuleFromName(p.neutral_rule).value_or(normalize::NeutralRule::kFirstFrame);
  m.neutral_in_canonical = entry.neutral_in_canonical;
  for (int k = 0; k < entry.num_frames(); ++k) {
    normalize::MotionFrame f;
    f.frame_index = entry.frame_indices[static_cast<size_t>(k)];
    f.timestamp_s = entry.timestamps_s[static_cast<size_t>(k)];
    f.valid = true;
    f.displacement = entry.displacement[static_cast<size_t>(k)];
    if (f.frame_index == p.neutral_frame) m.neutral_index = k;
    m.frames.push_back(std::move(f));
  }
  m.source_track = p.track;
  m.source_track_sha256 = p.track_sha256;
  m.source.source = p.video;
  m.source.source_sha256 = p.video_sha256;
  m.source.fps = entry.fps;
  m.source.width = p.video_width;
  m.source.height = p.video_height;
  m.source.coordinate_frame = "canonical";
  m.source.generator = p.tracker;
  m.source.settings_json = p.tracker_settings;
  m.generator = p.expcap_version;
  s.segment.onset = 0;
  s.segment.apex = entry.apex_index;
  s.segment.offset = entry.num_frames() - 1;
  s.person = entry.person;
  s.motion_file = p.input_kind == "motion" ? p.input : "";
  return s;
}

StoredAverage BuildAverage(Library& library, const std::string& expression,
                           const averaging::AverageOptions& options, ProgressFn progress) {
  options.Check();
  const std::vector<Entry> entries = library.Find(expression, "");
  Require(!entries.empty(), library.path().string() + ": no entry of expression '" + expression +
                                "' to average (see `expcap library list`)");
  std::vector<averaging::ExpressionSample> samples;
  std::vector<std::optional<int64_t>> ids;
  for (const Entry& e : entries) {
    samples.push_back(SampleOf(e));
    ids.push_back(e.id);
  }
  averaging::Expression average =
      averaging::AverageExpression(samples, expression, options, std::move(progress));
  average.generator = internal::ExpcapVersion() + " library average";
  // The contributors' provenance is the library's (the samples hold only the stored frames).
  if (average.contributors.size() == entries.size()) {
    for (size_t k = 0; k < entries.size(); ++k) average.contributors[k] = entries[k].AsContributor();
  }
  library.PutAverage(average, ids);
  auto stored = library.GetAverage(expression);
  Require(stored.has_value(), library.path().string() + ": the average of '" + expression +
                                  "' vanished after storing it (another process removed it?)");
  return *stored;
}

}  // namespace expcap::library
