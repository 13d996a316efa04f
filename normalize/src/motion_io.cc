#include <string>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/normalize/json_util.h"
#include "expcap/normalize/motion.h"

namespace expcap::normalize {
namespace {

using nlohmann::json;

json MetadataToJson(const landmarks::SequenceMetadata& m) {
  json j = {{"source", m.source},       {"source_sha256", m.source_sha256},
            {"fps", m.fps},             {"width", m.width},
            {"height", m.height},       {"scheme", m.scheme},
            {"coordinate_frame", m.coordinate_frame}, {"generator", m.generator}};
  j["settings"] = jsonio::SettingsToJson(m.settings_json);
  return j;
}

landmarks::SequenceMetadata MetadataFromJson(const json& j, const std::string& where) {
  landmarks::SequenceMetadata m;
  m.source = jsonio::OptionalString(j, "source", where);
  m.source_sha256 = jsonio::OptionalString(j, "source_sha256", where);
  m.fps = jsonio::NumberField(j, "fps", where);
  m.width = static_cast<int>(jsonio::IntField(j, "width", where));
  m.height = static_cast<int>(jsonio::IntField(j, "height", where));
  m.scheme = jsonio::OptionalString(j, "scheme", where);
  m.coordinate_frame = jsonio::OptionalString(j, "coordinate_frame", where);
  m.generator = jsonio::OptionalString(j, "generator", where);
  const auto it = j.find("settings");
  if (it != j.end() && !it->is_null()) {
    m.settings_json = it->is_string() ? it->get<std::string>() : it->dump();
  }
  return m;
}

json OptionsToJson(const NormalizeOptions& o) {
  return {{"method", MethodName(o.method)},
          {"stable_points", o.stable_points},
          {"huber_scale", o.huber_scale},
          {"max_iterations", o.max_iterations}};
}

NormalizeOptions OptionsFromJson(const json& j, const std::string& where) {
  NormalizeOptions o;
  const std::string method = jsonio::StringField(j, "method", where);
  const auto m = MethodFromName(method);
  Require(m.has_value(), where + ".method: unknown method '" + method + "'");
  o.method = *m;
  const json& points = jsonio::Field(j, "stable_points", where);
  Require(points.is_array(), where + ".stable_points: expected an array of point indices");
  o.stable_points.clear();
  for (const json& p : points) {
    Require(p.is_number_integer(), where + ".stable_points: expected integers");
    o.stable_points.push_back(p.get<int>());
  }
  o.huber_scale = jsonio::NumberField(j, "huber_scale", where);
  o.max_iterations = static_cast<int>(jsonio::IntField(j, "max_iterations", where));
  try {
    o.Check();
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
  return o;
}

}  // namespace

std::string MotionToJsonText(const Motion& motion) {
  json root;
  root["format"] = kMotionFormat;
  root["version"] = kMotionFormatVersion;
  root["scheme"] = landmarks::kSchemeName;
  root["units"] = "canonical";
  root["canonical_frame"] = {
      {"origin", "centroid of points 35, 44, 32 (outer eye corners, nose bottom)"},
      {"x_axis", "from point 35 to point 44"},
      {"y_axis", "x turned +90 degrees in image orientation (down the face)"},
      {"triangle_area", kCanonicalTriangleArea}};
  root["method"] = MethodName(motion.method);
  root["normalize_options"] = OptionsToJson(motion.normalize_options);
  const int ni = motion.neutral_index;
  root["neutral"] = {
      {"rule", NeutralRuleName(motion.neutral_rule)},
      {"index", ni},
      {"frame", ni >= 0 && ni < motion.num_frames()
                    ? motion.frames[static_cast<size_t>(ni)].frame_index
                    : int64_t{-1}},
      {"shape", jsonio::ShapeToJson(motion.neutral_in_canonical)}};
  root["source"] = {{"track", motion.source_track},
                    {"track_sha256", motion.source_track_sha256},
                    {"metadata", MetadataToJson(motion.source)}};
  root["generator"] = motion.generator;
  root["fps"] = motion.fps();
  json frames = json::array();
  for (const MotionFrame& f : motion.frames) {
    frames.push_back({{"frame", f.frame_index},
                      {"timestamp", f.timestamp_s},
                      {"valid", f.valid},
                      {"interpolated", f.interpolated},
                      {"displacement", f.valid ? jsonio::ShapeToJson(f.displacement) : json()},
                      {"canonical_from_image", jsonio::AffineToJson(f.canonical_from_image)}});
  }
  root["frames"] = std::move(frames);
  return root.dump(1);
}

Motion MotionFromJsonText(std::string_view text, std::string_view origin) {
  const std::string where(origin);
  const json root = jsonio::Parse(text, origin);
  jsonio::CheckHeader(root, kMotionFormat, kMotionFormatVersion, origin);
  jsonio::CheckScheme(root, origin);
  Motion motion;
  const std::string method = jsonio::StringField(root, "method", where);
  const auto m = MethodFromName(method);
  Require(m.has_value(), where + ".method: unknown method '" + method + "'");
  motion.method = *m;
  motion.normalize_options =
      OptionsFromJson(jsonio::Field(root, "normalize_options", where), where + ".normalize_options");
  const json& neutral = jsonio::Field(root, "neutral", where);
  const std::string rule = jsonio::StringField(neutral, "rule", where + ".neutral");
  const auto r = NeutralRuleFromName(rule);
  Require(r.has_value(), where + ".neutral.rule: unknown rule '" + rule + "'");
  motion.neutral_rule = *r;
  motion.neutral_index = static_cast<int>(jsonio::IntField(neutral, "index", where + ".neutral"));
  motion.neutral_in_canonical =
      jsonio::ShapeFromJson(jsonio::Field(neutral, "shape", where + ".neutral"), where + ".neutral.shape");
  const json& source = jsonio::Field(root, "source", where);
  motion.source_track = jsonio::OptionalString(source, "track", where + ".source");
  motion.source_track_sha256 = jsonio::OptionalString(source, "track_sha256", where + ".source");
  motion.source =
      MetadataFromJson(jsonio::Field(source, "metadata", where + ".source"), where + ".source.metadata");
  motion.generator = jsonio::OptionalString(root, "generator", where);
  const json& frames = jsonio::Field(root, "frames", where);
  Require(frames.is_array() && !frames.empty(), where + ".frames: expected a non-empty array");
  motion.frames.reserve(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    const std::string at = where + ".frames[" + std::to_string(k) + "]";
    const json& f = frames[k];
    MotionFrame out;
    out.frame_index = jsonio::IntField(f, "frame", at);
    out.timestamp_s = jsonio::NumberField(f, "timestamp", at);
    out.valid = jsonio::BoolField(f, "valid", at);
    out.interpolated = jsonio::BoolField(f, "interpolated", at);
    if (out.valid) {
      out.displacement = jsonio::ShapeFromJson(jsonio::Field(f, "displacement", at), at + ".displacement");
    }
    out.canonical_from_image =
        jsonio::AffineFromJson(jsonio::Field(f, "canonical_from_image", at), at + ".canonical_from_image");
    motion.frames.push_back(std::move(out));
  }
  Require(motion.neutral_index >= 0 && motion.neutral_index < motion.num_frames() &&
              motion.frames[static_cast<size_t>(motion.neutral_index)].valid,
          where + ".neutral.index: " + std::to_string(motion.neutral_index) +
              " is not a valid frame of the motion");
  return motion;
}

void WriteMotionJson(const Motion& motion, const std::filesystem::path& path) {
  WriteFileAtomically(path, MotionToJsonText(motion));
}

Motion ReadMotionJson(const std::filesystem::path& path) {
  return MotionFromJsonText(jsonio::ReadFileText(path), path.string());
}

}  // namespace expcap::normalize
