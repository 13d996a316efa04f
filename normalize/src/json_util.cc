#include "expcap/normalize/json_util.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "expcap/landmarks/scheme.h"

namespace expcap::normalize::jsonio {

using nlohmann::json;

json ShapeToJson(const landmarks::Shape& shape) {
  json points = json::array();
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const Eigen::Vector2d& p = shape[i];
    if (std::isfinite(p.x()) && std::isfinite(p.y())) {
      points.push_back({p.x(), p.y()});
    } else {
      points.push_back(nullptr);
    }
  }
  return points;
}

landmarks::Shape ShapeFromJson(const json& j, const std::string& where, bool allow_null) {
  Require(j.is_array(), where + ": expected an array of 59 [x,y] points");
  Require(j.size() == static_cast<size_t>(landmarks::kNumPoints),
          where + ": expected 59 points, got " + std::to_string(j.size()));
  landmarks::Shape shape;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const json& p = j[static_cast<size_t>(i)];
    const std::string at = where + "[" + std::to_string(i) + "]";
    if (p.is_null()) {
      Require(allow_null, at + ": point is null");
      continue;
    }
    Require(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number(),
            at + ": expected [x, y] numbers");
    const double x = p[0].get<double>(), y = p[1].get<double>();
    Require(std::isfinite(x) && std::isfinite(y), at + ": not finite");
    shape[i] = Eigen::Vector2d(x, y);
  }
  return shape;
}

json AffineToJson(const landmarks::Affine2d& t) {
  if (!t.allFinite()) return nullptr;
  return json::array({json::array({t(0, 0), t(0, 1), t(0, 2)}),
                      json::array({t(1, 0), t(1, 1), t(1, 2)})});
}

landmarks::Affine2d AffineFromJson(const json& j, const std::string& where) {
  if (j.is_null()) {
    return landmarks::Affine2d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
  Require(j.is_array() && j.size() == 2, where + ": expected [[a,b,c],[d,e,f]]");
  landmarks::Affine2d t;
  for (int r = 0; r < 2; ++r) {
    const json& row = j[static_cast<size_t>(r)];
    Require(row.is_array() && row.size() == 3, where + ": expected [[a,b,c],[d,e,f]]");
    for (int c = 0; c < 3; ++c) {
      const json& v = row[static_cast<size_t>(c)];
      Require(v.is_number(), where + ": expected numbers in [[a,b,c],[d,e,f]]");
      t(r, c) = v.get<double>();
      Require(std::isfinite(t(r, c)), where + ": not finite");
    }
  }
  return t;
}

const json& Field(const json& object, std::string_view key, const std::string& where) {
  Require(object.is_object(), where + ": expected an object");
  const auto it = object.find(std::string(key));
  Require(it != object.end(), where + "." + std::string(key) + ": missing");
  return *it;
}

double NumberField(const json& object, std::string_view key, const std::string& where) {
  const json& v = Field(object, key, where);
  Require(v.is_number(), where + "." + std::string(key) + ": expected a number");
  const double d = v.get<double>();
  Require(std::isfinite(d), where + "." + std::string(key) + ": not finite");
  return d;
}

int64_t IntField(const json& object, std::string_view key, const std::string& where) {
  const json& v = Field(object, key, where);
  Require(v.is_number_integer(), where + "." + std::string(key) + ": expected an integer");
  return v.get<int64_t>();
}

bool BoolField(const json& object, std::string_view key, const std::string& where) {
  const json& v = Field(object, key, where);
  Require(v.is_boolean(), where + "." + std::string(key) + ": expected true or false");
  return v.get<bool>();
}

std::string StringField(const json& object, std::string_view key, const std::string& where) {
  const json& v = Field(object, key, where);
  Require(v.is_string(), where + "." + std::string(key) + ": expected a string");
  return v.get<std::string>();
}

std::string OptionalString(const json& object, std::string_view key, const std::string& where) {
  Require(object.is_object(), where + ": expected an object");
  const auto it = object.find(std::string(key));
  if (it == object.end() || it->is_null()) return "";
  Require(it->is_string(), where + "." + std::string(key) + ": expected a string");
  return it->get<std::string>();
}

json Parse(std::string_view text, std::string_view origin) {
  return ParseJsonText(text, origin);
}

json SettingsToJson(const std::string& settings_json) {
  if (settings_json.empty()) return nullptr;
  json settings = json::parse(settings_json, nullptr, /*allow_exceptions=*/false);
  return settings.is_discarded() ? json(settings_json) : settings;
}

void CheckHeader(const json& root, std::string_view format, int version,
                 std::string_view origin) {
  const std::string where(origin);
  Require(root.is_object(), where + ": expected a JSON object");
  const auto it = root.find("format");
  Require(it != root.end() && it->is_string() && it->get<std::string>() == format,
          where + ": not an " + std::string(format) + " file (field \"format\" must be \"" +
              std::string(format) + "\")");
  const int64_t v = IntField(root, "version", where);
  Require(v >= 1 && v <= version, where + ": " + std::string(format) + " version " +
                                      std::to_string(v) + " is not supported (this expcap reads "
                                      "up to " + std::to_string(version) + ")");
}

void CheckScheme(const json& root, std::string_view origin) {
  const std::string where(origin);
  const std::string scheme = StringField(root, "scheme", where);
  Require(scheme == landmarks::kSchemeName,
          where + ".scheme: expected '" + std::string(landmarks::kSchemeName) + "', got '" +
              scheme + "'");
}

std::string ReadFileText(const std::filesystem::path& path) {
  return expcap::ReadFileText(path, "a JSON file");
}

}  // namespace expcap::normalize::jsonio
