#include "expcap/averaging/expression.h"

#include <cmath>
#include <string>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/normalize/canonical.h"
#include "expcap/normalize/json_util.h"

namespace expcap::averaging {
namespace {

using nlohmann::json;
namespace jsonio = normalize::jsonio;

json ContributorToJson(const Contributor& c) {
  return {{"person", c.person},
          {"video", c.video},
          {"video_sha256", c.video_sha256},
          {"track", c.track},
          {"track_sha256", c.track_sha256},
          {"motion", c.motion},
          {"first_frame", c.first_frame},
          {"apex_frame", c.apex_frame},
          {"last_frame", c.last_frame},
          {"normalization", c.normalization},
          {"tracker", c.tracker},
          {"tracker_settings", c.tracker_settings}};
}

Contributor ContributorFromJson(const json& j, const std::string& where) {
  Contributor c;
  c.person = jsonio::OptionalString(j, "person", where);
  c.video = jsonio::OptionalString(j, "video", where);
  c.video_sha256 = jsonio::OptionalString(j, "video_sha256", where);
  c.track = jsonio::OptionalString(j, "track", where);
  c.track_sha256 = jsonio::OptionalString(j, "track_sha256", where);
  c.motion = jsonio::OptionalString(j, "motion", where);
  c.first_frame = jsonio::IntField(j, "first_frame", where);
  c.apex_frame = jsonio::IntField(j, "apex_frame", where);
  c.last_frame = jsonio::IntField(j, "last_frame", where);
  c.normalization = jsonio::OptionalString(j, "normalization", where);
  c.tracker = jsonio::OptionalString(j, "tracker", where);
  c.tracker_settings = jsonio::OptionalString(j, "tracker_settings", where);
  return c;
}

std::vector<landmarks::Shape> ShapesFromJson(const json& j, const std::string& where) {
  Require(j.is_array(), where + ": expected an array of frames");
  std::vector<landmarks::Shape> out;
  out.reserve(j.size());
  for (size_t k = 0; k < j.size(); ++k) {
    out.push_back(jsonio::ShapeFromJson(j[k], where + "[" + std::to_string(k) + "]"));
  }
  return out;
}

}  // namespace

std::string_view ExpressionKindName(ExpressionKind kind) {
  return kind == ExpressionKind::kAverage ? "average" : "personal";
}

std::optional<ExpressionKind> ExpressionKindFromName(std::string_view name) {
  if (name == "average") return ExpressionKind::kAverage;
  if (name == "personal") return ExpressionKind::kPersonal;
  return std::nullopt;
}

landmarks::Shape Expression::MeanShapeInCanonical(int k) const {
  return neutral_in_canonical + mean_displacement.at(static_cast<size_t>(k));
}

void Expression::Check() const {
  const std::string what = "expression '" + name + "'";
  Require(!mean_displacement.empty(), what + ": has no frames");
  Require(stddev_displacement.size() == mean_displacement.size(),
          what + ": " + std::to_string(mean_displacement.size()) + " mean frames but " +
              std::to_string(stddev_displacement.size()) + " stddev frames");
  Require(std::isfinite(fps) && fps > 0, what + ": fps must be > 0, got " + std::to_string(fps));
  Require(apex_index >= 0 && apex_index < num_frames(),
          what + ": apex_index " + std::to_string(apex_index) + " outside 0.." +
              std::to_string(num_frames() - 1));
  Require(neutral_in_canonical.AllFinite(), what + ": neutral shape has non-finite points");
  for (int k = 0; k < num_frames(); ++k) {
    Require(mean_displacement[static_cast<size_t>(k)].AllFinite() &&
                stddev_displacement[static_cast<size_t>(k)].AllFinite(),
            what + ": frame " + std::to_string(k) + " has non-finite values");
  }
}

std::string ExpressionToJsonText(const Expression& e) {
  json root;
  root["format"] = kExpressionFormat;
  root["version"] = kExpressionFormatVersion;
  root["scheme"] = landmarks::kSchemeName;
  root["units"] = "canonical";
  root["canonical_triangle_area"] = normalize::kCanonicalTriangleArea;
  root["name"] = e.name;
  root["kind"] = ExpressionKindName(e.kind);
  root["fps"] = e.fps;
  root["apex_index"] = e.apex_index;
  root["alignment"] = e.alignment;
  root["neutral"] = jsonio::ShapeToJson(e.neutral_in_canonical);
  json mean = json::array(), stddev = json::array();
  for (const auto& s : e.mean_displacement) mean.push_back(jsonio::ShapeToJson(s));
  for (const auto& s : e.stddev_displacement) stddev.push_back(jsonio::ShapeToJson(s));
  root["mean_displacement"] = std::move(mean);
  root["stddev_displacement"] = std::move(stddev);
  json contributors = json::array();
  for (const Contributor& c : e.contributors) contributors.push_back(ContributorToJson(c));
  root["contributors"] = std::move(contributors);
  root["generator"] = e.generator;
  root["settings"] = jsonio::SettingsToJson(e.settings_json);
  return root.dump(1);
}

Expression ExpressionFromJsonText(std::string_view text, std::string_view origin) {
  const std::string where(origin);
  const json root = jsonio::Parse(text, origin);
  jsonio::CheckHeader(root, kExpressionFormat, kExpressionFormatVersion, origin);
  jsonio::CheckScheme(root, origin);
  Expression e;
  e.name = jsonio::StringField(root, "name", where);
  const std::string kind = jsonio::StringField(root, "kind", where);
  const auto k = ExpressionKindFromName(kind);
  Require(k.has_value(), where + ".kind: expected 'average' or 'personal', got '" + kind + "'");
  e.kind = *k;
  e.fps = jsonio::NumberField(root, "fps", where);
  e.apex_index = static_cast<int>(jsonio::IntField(root, "apex_index", where));
  e.alignment = jsonio::OptionalString(root, "alignment", where);
  e.neutral_in_canonical =
      jsonio::ShapeFromJson(jsonio::Field(root, "neutral", where), where + ".neutral");
  e.mean_displacement = ShapesFromJson(jsonio::Field(root, "mean_displacement", where),
                                       where + ".mean_displacement");
  e.stddev_displacement = ShapesFromJson(jsonio::Field(root, "stddev_displacement", where),
                                         where + ".stddev_displacement");
  const json& contributors = jsonio::Field(root, "contributors", where);
  Require(contributors.is_array(), where + ".contributors: expected an array");
  for (size_t i = 0; i < contributors.size(); ++i) {
    e.contributors.push_back(
        ContributorFromJson(contributors[i], where + ".contributors[" + std::to_string(i) + "]"));
  }
  e.generator = jsonio::OptionalString(root, "generator", where);
  const auto it = root.find("settings");
  if (it != root.end() && !it->is_null()) {
    e.settings_json = it->is_string() ? it->get<std::string>() : it->dump();
  }
  try {
    e.Check();
  } catch (const Error& err) {
    throw Error(where + ": " + err.what());
  }
  return e;
}

void WriteExpressionJson(const Expression& expression, const std::filesystem::path& path) {
  expression.Check();
  WriteFileAtomically(path, ExpressionToJsonText(expression));
}

Expression ReadExpressionJson(const std::filesystem::path& path) {
  return ExpressionFromJsonText(jsonio::ReadFileText(path), path.string());
}

}  // namespace expcap::averaging
