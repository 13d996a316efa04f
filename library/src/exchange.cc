#include "expcap/library/exchange.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"

namespace expcap::library {
namespace {

using nlohmann::json;
using landmarks::kNumPoints;
using landmarks::Shape;

constexpr const char* kFormat = "expcap-library";

// ---------- JSON ----------

json ShapeJson(const Shape& s) {
  json a = json::array();
  for (int i = 0; i < kNumPoints; ++i) a.push_back({s[i].x(), s[i].y()});
  return a;
}
json ShapesJson(const std::vector<Shape>& v) {
  json a = json::array();
  for (const Shape& s : v) a.push_back(ShapeJson(s));
  return a;
}

// Strict accessors: a missing or mistyped field is an error naming it.
const json& Field(const json& j, const char* key, const std::string& where) {
  Require(j.is_object(), where + ": expected an object");
  auto it = j.find(key);
  Require(it != j.end(), where + ": missing field '" + key + "'");
  return *it;
}
std::string Str(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  Require(v.is_string(), where + ": field '" + key + "' must be a string");
  return v.get<std::string>();
}
double Num(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  Require(v.is_number(), where + ": field '" + key + "' must be a number");
  const double d = v.get<double>();
  Require(std::isfinite(d), where + ": field '" + key + "' is not finite");
  return d;
}
int64_t Int(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  Require(v.is_number_integer(), where + ": field '" + key + "' must be an integer");
  return v.get<int64_t>();
}
Shape ShapeFrom(const json& a, const std::string& where) {
  Require(a.is_array() && a.size() == static_cast<size_t>(kNumPoints),
          where + ": expected " + std::to_string(kNumPoints) + " points [x, y]");
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) {
    const json& p = a[static_cast<size_t>(i)];
    Require(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number(),
            where + ": point " + std::to_string(i) + " must be [x, y] numbers");
    s[i] = Eigen::Vector2d(p[0].get<double>(), p[1].get<double>());
    Require(s[i].allFinite(), where + ": point " + std::to_string(i) + " is not finite");
  }
  return s;
}
std::vector<Shape> ShapesFrom(const json& a, const std::string& where) {
  Require(a.is_array(), where + ": expected an array of shapes");
  std::vector<Shape> v;
  for (size_t k = 0; k < a.size(); ++k) v.push_back(ShapeFrom(a[k], where + " frame " + std::to_string(k)));
  return v;
}

json ProvenanceJson(const EntryProvenance& p) {
  return {{"video", p.video},
          {"video_sha256", p.video_sha256},
          {"video_fps", p.video_fps},
          {"video_width", p.video_width},
          {"video_height", p.video_height},
          {"track", p.track},
          {"track_sha256", p.track_sha256},
          {"tracker", p.tracker},
          {"tracker_settings", p.tracker_settings},
          {"input", p.input},
          {"input_sha256", p.input_sha256},
          {"input_kind", p.input_kind},
          {"first_frame", p.first_frame},
          {"apex_frame", p.apex_frame},
          {"last_frame", p.last_frame},
          {"neutral_frame", p.neutral_frame},
          {"normalization", p.normalization},
          {"normalization_json", p.normalization_json},
          {"neutral_rule", p.neutral_rule},
          {"expcap_version", p.expcap_version},
          {"created_at", p.created_at}};
}
EntryProvenance ProvenanceFrom(const json& j, const std::string& w) {
  EntryProvenance p;
  p.video = Str(j, "video", w);
  p.video_sha256 = Str(j, "video_sha256", w);
  p.video_fps = Num(j, "video_fps", w);
  p.video_width = static_cast<int>(Int(j, "video_width", w));
  p.video_height = static_cast<int>(Int(j, "video_height", w));
  p.track = Str(j, "track", w);
  p.track_sha256 = Str(j, "track_sha256", w);
  p.tracker = Str(j, "tracker", w);
  p.tracker_settings = Str(j, "tracker_settings", w);
  p.input = Str(j, "input", w);
  p.input_sha256 = Str(j, "input_sha256", w);
  p.input_kind = Str(j, "input_kind", w);
  p.first_frame = Int(j, "first_frame", w);
  p.apex_frame = Int(j, "apex_frame", w);
  p.last_frame = Int(j, "last_frame", w);
  p.neutral_frame = Int(j, "neutral_frame", w);
  p.normalization = Str(j, "normalization", w);
  p.normalization_json = Str(j, "normalization_json", w);
  p.neutral_rule = Str(j, "neutral_rule", w);
  p.expcap_version = Str(j, "expcap_version", w);
  p.created_at = Str(j, "created_at", w);
  return p;
}

json ContributorJson(const averaging::Contributor& c) {
  return {{"person", c.person},           {"video", c.video},
          {"video_sha256", c.video_sha256}, {"track", c.track},
          {"track_sha256", c.track_sha256}, {"motion", c.motion},
          {"first_frame", c.first_frame},   {"apex_frame", c.apex_frame},
          {"last_frame", c.last_frame},     {"normalization", c.normalization},
          {"tracker_settings", c.tracker_settings}, {"tracker", c.tracker}};
}
averaging::Contributor ContributorFrom(const json& j, const std::string& w) {
  averaging::Contributor c;
  c.person = Str(j, "person", w);
  c.video = Str(j, "video", w);
  c.video_sha256 = Str(j, "video_sha256", w);
  c.track = Str(j, "track", w);
  c.track_sha256 = Str(j, "track_sha256", w);
  c.motion = Str(j, "motion", w);
  c.first_frame = Int(j, "first_frame", w);
  c.apex_frame = Int(j, "apex_frame", w);
  c.last_frame = Int(j, "last_frame", w);
  c.normalization = Str(j, "normalization", w);
  c.tracker_settings = Str(j, "tracker_settings", w);
  c.tracker = Str(j, "tracker", w);
  return c;
}

// ---------- CSV ----------

std::string Quote(const std::string& field) {
  if (field.find_first_of(",\"\r\n") == std::string::npos && !field.empty() &&
      field.front() != ' ' && field.back() != ' ') {
    return field;
  }
  if (field.empty()) return "";
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}
std::string Num17(double d) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", d);
  return buf;
}

class CsvOut {
 public:
  explicit CsvOut(const std::filesystem::path& path) : writer_(path) {}
  void Row(const std::vector<std::string>& fields) {
    for (size_t i = 0; i < fields.size(); ++i) {
      if (i) writer_.stream() << ',';
      writer_.stream() << Quote(fields[i]);
    }
    writer_.stream() << '\n';
  }
  void Commit() { writer_.Commit(); }

 private:
  AtomicFileWriter writer_;
};

void AppendShape(std::vector<std::string>& row, const Shape& s) {
  for (int i = 0; i < kNumPoints; ++i) row.push_back(Num17(s[i].x()));
  for (int i = 0; i < kNumPoints; ++i) row.push_back(Num17(s[i].y()));
}
void AppendShapeHeader(std::vector<std::string>& row, const std::string& x, const std::string& y) {
  for (int i = 0; i < kNumPoints; ++i) row.push_back(x + std::to_string(i));
  for (int i = 0; i < kNumPoints; ++i) row.push_back(y + std::to_string(i));
}

// A parsed CSV file: header names and rows, with line numbers for messages.
struct CsvTable {
  std::string file;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;  // line where each row starts
  std::map<std::string, size_t> column;

  std::string Where(size_t r, const std::string& name) const {
    return file + ":" + std::to_string(lines[r]) + ": field " + name;
  }
  const std::string& Get(size_t r, const std::string& name) const {
    auto it = column.find(name);
    Require(it != column.end(), file + ": missing column '" + name + "'");
    return rows[r][it->second];
  }
  double GetDouble(size_t r, const std::string& name) const {
    const std::string& s = Get(r, name);
    char* end = nullptr;
    errno = 0;
    const double d = std::strtod(s.c_str(), &end);
    Require(!s.empty() && end == s.c_str() + s.size() && errno == 0 && std::isfinite(d),
            Where(r, name) + ": not a finite number '" + s + "'");
    return d;
  }
  int64_t GetInt(size_t r, const std::string& name) const {
    const std::string& s = Get(r, name);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s.c_str(), &end, 10);
    Require(!s.empty() && end == s.c_str() + s.size() && errno == 0,
            Where(r, name) + ": not an integer '" + s + "'");
    return v;
  }
  Shape GetShape(size_t r, const std::string& x, const std::string& y) const {
    Shape s;
    for (int i = 0; i < kNumPoints; ++i) {
      s[i] = Eigen::Vector2d(GetDouble(r, x + std::to_string(i)), GetDouble(r, y + std::to_string(i)));
    }
    return s;
  }
};

CsvTable ReadCsv(const std::filesystem::path& path) {
  CsvTable t;
  t.file = path.string();
  const std::string text =
      ReadFileText(path, "a CSV file", "an exported CSV library folder holds it");
  std::vector<std::vector<std::string>> records;
  std::vector<int> lines;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, field_started = false;
  int line = 1, row_line = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          field += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"' && !field_started) {
      quoted = true;
      field_started = true;
    } else if (c == ',') {
      row.push_back(std::move(field));
      field.clear();
      field_started = false;
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      row.push_back(std::move(field));
      field.clear();
      field_started = false;
      records.push_back(std::move(row));
      lines.push_back(row_line);
      row.clear();
      ++line;
      row_line = line;
    } else {
      field += c;
      field_started = true;
    }
  }
  Require(!quoted, t.file + ":" + std::to_string(row_line) + ": unterminated quoted field");
  if (field_started || !row.empty()) {
    row.push_back(std::move(field));
    records.push_back(std::move(row));
    lines.push_back(row_line);
  }
  Require(!records.empty(), t.file + ": empty (expected a header line)");
  t.header = records.front();
  for (size_t i = 0; i < t.header.size(); ++i) t.column[t.header[i]] = i;
  for (size_t r = 1; r < records.size(); ++r) {
    Require(records[r].size() == t.header.size(),
            t.file + ":" + std::to_string(lines[r]) + ": " + std::to_string(records[r].size()) +
                " fields, the header has " + std::to_string(t.header.size()));
    t.rows.push_back(std::move(records[r]));
    t.lines.push_back(lines[r]);
  }
  return t;
}

const std::vector<std::string> kProvenanceColumns = {
    "video", "video_sha256", "video_fps", "video_width", "video_height", "track", "track_sha256",
    "tracker", "tracker_settings", "input", "input_sha256", "input_kind", "first_frame",
    "apex_frame", "last_frame", "neutral_frame", "normalization", "normalization_json",
    "neutral_rule", "expcap_version", "created_at"};
const std::vector<std::string> kContributorColumns = {
    "person", "video", "video_sha256", "track", "track_sha256", "motion", "first_frame",
    "apex_frame", "last_frame", "normalization", "tracker_settings", "tracker"};

void ExportCsv(const LibraryContent& c, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  Require(std::filesystem::is_directory(dir, ec),
          dir.string() + ": cannot create the export folder (" + ec.message() + ")");
  {
    CsvOut f(dir / "library.csv");
    f.Row({"key", "value"});
    f.Row({"format", kFormat});
    f.Row({"version", std::to_string(kExchangeFormatVersion)});
    f.Row({"schema_version", std::to_string(c.schema_version)});
    f.Row({"scheme", std::string(landmarks::kSchemeName)});
    f.Row({"units", "canonical"});
    f.Commit();
  }
  {
    CsvOut f(dir / "people.csv");
    f.Row({"id", "notes", "created_at"});
    for (const Person& p : c.people) f.Row({p.id, p.notes, p.created_at});
    f.Commit();
  }
  {
    CsvOut f(dir / "entries.csv");
    CsvOut fr(dir / "entry_frames.csv");
    std::vector<std::string> h = {"id", "expression", "person", "fps", "apex_index", "num_frames"};
    h.insert(h.end(), kProvenanceColumns.begin(), kProvenanceColumns.end());
    AppendShapeHeader(h, "neutral_x_", "neutral_y_");
    f.Row(h);
    std::vector<std::string> hf = {"entry_id", "frame", "timestamp"};
    AppendShapeHeader(hf, "dx_", "dy_");
    fr.Row(hf);
    for (const Entry& e : c.entries) {
      const json pj = ProvenanceJson(e.provenance);
      std::vector<std::string> row = {std::to_string(e.id), e.expression, e.person, Num17(e.fps),
                                      std::to_string(e.apex_index), std::to_string(e.num_frames())};
      for (const std::string& col : kProvenanceColumns) {
        const json& v = pj[col];
        row.push_back(v.is_string() ? v.get<std::string>()
                                    : v.is_number_float() ? Num17(v.get<double>()) : v.dump());
      }
      AppendShape(row, e.neutral_in_canonical);
      f.Row(row);
      for (int k = 0; k < e.num_frames(); ++k) {
        std::vector<std::string> r = {std::to_string(e.id), std::to_string(e.frame_indices[static_cast<size_t>(k)]),
                                      Num17(e.timestamps_s[static_cast<size_t>(k)])};
        AppendShape(r, e.displacement[static_cast<size_t>(k)]);
        fr.Row(r);
      }
    }
    f.Commit();
    fr.Commit();
  }
  {
    CsvOut f(dir / "averages.csv");
    CsvOut fr(dir / "average_frames.csv");
    CsvOut fm(dir / "average_members.csv");
    std::vector<std::string> h = {"id", "name", "fps", "apex_index", "alignment", "generator",
                                  "settings_json", "created_at", "num_frames"};
    AppendShapeHeader(h, "neutral_x_", "neutral_y_");
    f.Row(h);
    std::vector<std::string> hf = {"average_id", "index"};
    AppendShapeHeader(hf, "mean_dx_", "mean_dy_");
    AppendShapeHeader(hf, "std_dx_", "std_dy_");
    fr.Row(hf);
    std::vector<std::string> hm = {"average_id", "position", "entry_id"};
    hm.insert(hm.end(), kContributorColumns.begin(), kContributorColumns.end());
    fm.Row(hm);
    for (const StoredAverage& a : c.averages) {
      const averaging::Expression& x = a.expression;
      std::vector<std::string> row = {std::to_string(a.id), x.name, Num17(x.fps),
                                      std::to_string(x.apex_index), x.alignment, x.generator,
                                      x.settings_json, a.created_at, std::to_string(x.num_frames())};
      AppendShape(row, x.neutral_in_canonical);
      f.Row(row);
      for (int k = 0; k < x.num_frames(); ++k) {
        std::vector<std::string> r = {std::to_string(a.id), std::to_string(k)};
        AppendShape(r, x.mean_displacement[static_cast<size_t>(k)]);
        AppendShape(r, x.stddev_displacement[static_cast<size_t>(k)]);
        fr.Row(r);
      }
      for (size_t k = 0; k < x.contributors.size(); ++k) {
        const json cj = ContributorJson(x.contributors[k]);
        std::vector<std::string> r = {std::to_string(a.id), std::to_string(k),
                                      a.entry_ids[k] ? std::to_string(*a.entry_ids[k]) : ""};
        for (const std::string& col : kContributorColumns) {
          const json& v = cj[col];
          r.push_back(v.is_string() ? v.get<std::string>() : v.dump());
        }
        fm.Row(r);
      }
    }
    f.Commit();
    fr.Commit();
    fm.Commit();
  }
}

EntryProvenance ProvenanceFromCsv(const CsvTable& t, size_t r) {
  EntryProvenance p;
  p.video = t.Get(r, "video");
  p.video_sha256 = t.Get(r, "video_sha256");
  p.video_fps = t.GetDouble(r, "video_fps");
  p.video_width = static_cast<int>(t.GetInt(r, "video_width"));
  p.video_height = static_cast<int>(t.GetInt(r, "video_height"));
  p.track = t.Get(r, "track");
  p.track_sha256 = t.Get(r, "track_sha256");
  p.tracker = t.Get(r, "tracker");
  p.tracker_settings = t.Get(r, "tracker_settings");
  p.input = t.Get(r, "input");
  p.input_sha256 = t.Get(r, "input_sha256");
  p.input_kind = t.Get(r, "input_kind");
  p.first_frame = t.GetInt(r, "first_frame");
  p.apex_frame = t.GetInt(r, "apex_frame");
  p.last_frame = t.GetInt(r, "last_frame");
  p.neutral_frame = t.GetInt(r, "neutral_frame");
  p.normalization = t.Get(r, "normalization");
  p.normalization_json = t.Get(r, "normalization_json");
  p.neutral_rule = t.Get(r, "neutral_rule");
  p.expcap_version = t.Get(r, "expcap_version");
  p.created_at = t.Get(r, "created_at");
  return p;
}

LibraryContent ImportCsv(const std::filesystem::path& dir) {
  LibraryContent c;
  const CsvTable lib = ReadCsv(dir / "library.csv");
  std::map<std::string, std::string> kv;
  for (size_t r = 0; r < lib.rows.size(); ++r) kv[lib.Get(r, "key")] = lib.Get(r, "value");
  Require(kv["format"] == kFormat, lib.file + ": format is '" + kv["format"] + "', expected '" +
                                       kFormat + "' (not an exported expcap library)");
  Require(kv["version"] == std::to_string(kExchangeFormatVersion),
          lib.file + ": export format version '" + kv["version"] + "' is not supported (expected " +
              std::to_string(kExchangeFormatVersion) + ")");
  Require(kv["scheme"] == landmarks::kSchemeName, lib.file + ": point scheme '" + kv["scheme"] +
                                                      "', expected expcap59");
  c.schema_version = std::atoi(kv["schema_version"].c_str());

  const CsvTable people = ReadCsv(dir / "people.csv");
  for (size_t r = 0; r < people.rows.size(); ++r) {
    c.people.push_back({people.Get(r, "id"), people.Get(r, "notes"), people.Get(r, "created_at")});
  }
  const CsvTable entries = ReadCsv(dir / "entries.csv");
  const CsvTable frames = ReadCsv(dir / "entry_frames.csv");
  std::map<int64_t, size_t> entry_at;
  for (size_t r = 0; r < entries.rows.size(); ++r) {
    Entry e;
    e.id = entries.GetInt(r, "id");
    e.expression = entries.Get(r, "expression");
    e.person = entries.Get(r, "person");
    e.fps = entries.GetDouble(r, "fps");
    e.apex_index = static_cast<int>(entries.GetInt(r, "apex_index"));
    e.provenance = ProvenanceFromCsv(entries, r);
    e.neutral_in_canonical = entries.GetShape(r, "neutral_x_", "neutral_y_");
    Require(entry_at.emplace(e.id, c.entries.size()).second,
            entries.Where(r, "id") + ": duplicate entry id " + std::to_string(e.id));
    c.entries.push_back(std::move(e));
  }
  for (size_t r = 0; r < frames.rows.size(); ++r) {
    const int64_t id = frames.GetInt(r, "entry_id");
    auto it = entry_at.find(id);
    Require(it != entry_at.end(), frames.Where(r, "entry_id") + ": no entry " + std::to_string(id) +
                                      " in entries.csv");
    Entry& e = c.entries[it->second];
    e.frame_indices.push_back(frames.GetInt(r, "frame"));
    e.timestamps_s.push_back(frames.GetDouble(r, "timestamp"));
    e.displacement.push_back(frames.GetShape(r, "dx_", "dy_"));
  }
  for (size_t r = 0; r < entries.rows.size(); ++r) {
    const Entry& e = c.entries[r];
    Require(e.num_frames() == entries.GetInt(r, "num_frames"),
            entries.Where(r, "num_frames") + ": entry " + std::to_string(e.id) + " has " +
                std::to_string(e.num_frames()) + " rows in entry_frames.csv");
  }

  const CsvTable averages = ReadCsv(dir / "averages.csv");
  const CsvTable avg_frames = ReadCsv(dir / "average_frames.csv");
  const CsvTable members = ReadCsv(dir / "average_members.csv");
  std::map<int64_t, size_t> average_at;
  for (size_t r = 0; r < averages.rows.size(); ++r) {
    StoredAverage a;
    a.id = averages.GetInt(r, "id");
    averaging::Expression& x = a.expression;
    x.kind = averaging::ExpressionKind::kAverage;
    x.name = averages.Get(r, "name");
    x.fps = averages.GetDouble(r, "fps");
    x.apex_index = static_cast<int>(averages.GetInt(r, "apex_index"));
    x.alignment = averages.Get(r, "alignment");
    x.generator = averages.Get(r, "generator");
    x.settings_json = averages.Get(r, "settings_json");
    a.created_at = averages.Get(r, "created_at");
    x.neutral_in_canonical = averages.GetShape(r, "neutral_x_", "neutral_y_");
    Require(average_at.emplace(a.id, c.averages.size()).second,
            averages.Where(r, "id") + ": duplicate average id");
    c.averages.push_back(std::move(a));
  }
  for (size_t r = 0; r < avg_frames.rows.size(); ++r) {
    auto it = average_at.find(avg_frames.GetInt(r, "average_id"));
    Require(it != average_at.end(), avg_frames.Where(r, "average_id") + ": no such average");
    averaging::Expression& x = c.averages[it->second].expression;
    x.mean_displacement.push_back(avg_frames.GetShape(r, "mean_dx_", "mean_dy_"));
    x.stddev_displacement.push_back(avg_frames.GetShape(r, "std_dx_", "std_dy_"));
  }
  for (size_t r = 0; r < members.rows.size(); ++r) {
    auto it = average_at.find(members.GetInt(r, "average_id"));
    Require(it != average_at.end(), members.Where(r, "average_id") + ": no such average");
    StoredAverage& a = c.averages[it->second];
    if (members.Get(r, "entry_id").empty()) {
      a.entry_ids.push_back(std::nullopt);
    } else {
      a.entry_ids.push_back(members.GetInt(r, "entry_id"));
    }
    averaging::Contributor m;
    m.person = members.Get(r, "person");
    m.video = members.Get(r, "video");
    m.video_sha256 = members.Get(r, "video_sha256");
    m.track = members.Get(r, "track");
    m.track_sha256 = members.Get(r, "track_sha256");
    m.motion = members.Get(r, "motion");
    m.first_frame = members.GetInt(r, "first_frame");
    m.apex_frame = members.GetInt(r, "apex_frame");
    m.last_frame = members.GetInt(r, "last_frame");
    m.normalization = members.Get(r, "normalization");
    m.tracker_settings = members.Get(r, "tracker_settings");
    m.tracker = members.Get(r, "tracker");
    a.expression.contributors.push_back(std::move(m));
  }
  for (const StoredAverage& a : c.averages) a.expression.Check();
  for (const Entry& e : c.entries) e.Check();
  return c;
}

}  // namespace

std::string ContentToJsonText(const LibraryContent& c) {
  json j;
  j["format"] = kFormat;
  j["version"] = kExchangeFormatVersion;
  j["schema_version"] = c.schema_version;
  j["scheme"] = std::string(landmarks::kSchemeName);
  j["units"] = "canonical";
  json people = json::array();
  for (const Person& p : c.people) people.push_back({{"id", p.id}, {"notes", p.notes}, {"created_at", p.created_at}});
  j["people"] = people;
  json entries = json::array();
  for (const Entry& e : c.entries) {
    entries.push_back({{"id", e.id},
                       {"expression", e.expression},
                       {"person", e.person},
                       {"fps", e.fps},
                       {"apex_index", e.apex_index},
                       {"frame_indices", e.frame_indices},
                       {"timestamps", e.timestamps_s},
                       {"neutral", ShapeJson(e.neutral_in_canonical)},
                       {"displacement", ShapesJson(e.displacement)},
                       {"provenance", ProvenanceJson(e.provenance)}});
  }
  j["entries"] = entries;
  json averages = json::array();
  for (const StoredAverage& a : c.averages) {
    const averaging::Expression& x = a.expression;
    json ids = json::array();
    for (const auto& id : a.entry_ids) ids.push_back(id ? json(*id) : json(nullptr));
    json contributors = json::array();
    for (const auto& m : x.contributors) contributors.push_back(ContributorJson(m));
    averages.push_back({{"id", a.id},
                        {"name", x.name},
                        {"fps", x.fps},
                        {"apex_index", x.apex_index},
                        {"alignment", x.alignment},
                        {"generator", x.generator},
                        {"settings_json", x.settings_json},
                        {"created_at", a.created_at},
                        {"neutral", ShapeJson(x.neutral_in_canonical)},
                        {"mean_displacement", ShapesJson(x.mean_displacement)},
                        {"stddev_displacement", ShapesJson(x.stddev_displacement)},
                        {"contributors", contributors},
                        {"entry_ids", ids}});
  }
  j["averages"] = averages;
  return j.dump(1) + "\n";
}

LibraryContent ContentFromJsonText(const std::string& text, const std::string& origin) {
  const json j = ParseJsonText(text, origin);
  Require(j.is_object() && j.value("format", "") == kFormat,
          origin + ": not an exported expcap library (\"format\" must be \"" + kFormat + "\")");
  Require(Int(j, "version", origin) == kExchangeFormatVersion,
          origin + ": export format version " + j["version"].dump() + " is not supported");
  Require(Str(j, "scheme", origin) == landmarks::kSchemeName, origin + ": point scheme must be expcap59");
  LibraryContent c;
  c.schema_version = static_cast<int>(Int(j, "schema_version", origin));
  const json& people = Field(j, "people", origin);
  Require(people.is_array(), origin + ": 'people' must be an array");
  for (size_t k = 0; k < people.size(); ++k) {
    const std::string w = origin + ": people[" + std::to_string(k) + "]";
    c.people.push_back({Str(people[k], "id", w), Str(people[k], "notes", w), Str(people[k], "created_at", w)});
  }
  const json& entries = Field(j, "entries", origin);
  Require(entries.is_array(), origin + ": 'entries' must be an array");
  for (size_t k = 0; k < entries.size(); ++k) {
    const json& x = entries[k];
    const std::string w = origin + ": entries[" + std::to_string(k) + "]";
    Entry e;
    e.id = Int(x, "id", w);
    e.expression = Str(x, "expression", w);
    e.person = Str(x, "person", w);
    e.fps = Num(x, "fps", w);
    e.apex_index = static_cast<int>(Int(x, "apex_index", w));
    const json& fi = Field(x, "frame_indices", w);
    const json& ts = Field(x, "timestamps", w);
    Require(fi.is_array() && ts.is_array(), w + ": frame_indices and timestamps must be arrays");
    for (const json& v : fi) {
      Require(v.is_number_integer(), w + ": frame_indices must hold integers");
      e.frame_indices.push_back(v.get<int64_t>());
    }
    for (const json& v : ts) {
      Require(v.is_number(), w + ": timestamps must hold numbers");
      e.timestamps_s.push_back(v.get<double>());
    }
    e.neutral_in_canonical = ShapeFrom(Field(x, "neutral", w), w + " neutral");
    e.displacement = ShapesFrom(Field(x, "displacement", w), w + " displacement");
    e.provenance = ProvenanceFrom(Field(x, "provenance", w), w + " provenance");
    try {
      e.Check();
    } catch (const Error& err) {
      throw Error(w + ": " + err.what());
    }
    c.entries.push_back(std::move(e));
  }
  const json& averages = Field(j, "averages", origin);
  Require(averages.is_array(), origin + ": 'averages' must be an array");
  for (size_t k = 0; k < averages.size(); ++k) {
    const json& x = averages[k];
    const std::string w = origin + ": averages[" + std::to_string(k) + "]";
    StoredAverage a;
    a.id = Int(x, "id", w);
    a.created_at = Str(x, "created_at", w);
    averaging::Expression& ex = a.expression;
    ex.kind = averaging::ExpressionKind::kAverage;
    ex.name = Str(x, "name", w);
    ex.fps = Num(x, "fps", w);
    ex.apex_index = static_cast<int>(Int(x, "apex_index", w));
    ex.alignment = Str(x, "alignment", w);
    ex.generator = Str(x, "generator", w);
    ex.settings_json = Str(x, "settings_json", w);
    ex.neutral_in_canonical = ShapeFrom(Field(x, "neutral", w), w + " neutral");
    ex.mean_displacement = ShapesFrom(Field(x, "mean_displacement", w), w + " mean_displacement");
    ex.stddev_displacement = ShapesFrom(Field(x, "stddev_displacement", w), w + " stddev_displacement");
    const json& contributors = Field(x, "contributors", w);
    const json& ids = Field(x, "entry_ids", w);
    Require(contributors.is_array() && ids.is_array() && contributors.size() == ids.size(),
            w + ": contributors and entry_ids must be arrays of the same length");
    for (size_t m = 0; m < contributors.size(); ++m) {
      ex.contributors.push_back(ContributorFrom(contributors[m], w + " contributors[" + std::to_string(m) + "]"));
      Require(ids[m].is_null() || ids[m].is_number_integer(), w + ": entry_ids must hold integers or null");
      a.entry_ids.push_back(ids[m].is_null() ? std::nullopt : std::optional<int64_t>(ids[m].get<int64_t>()));
    }
    try {
      ex.Check();
    } catch (const Error& err) {
      throw Error(w + ": " + err.what());
    }
    c.averages.push_back(std::move(a));
  }
  return c;
}

void ExportContent(const LibraryContent& content, ExchangeFormat format,
                   const std::filesystem::path& path) {
  if (format == ExchangeFormat::kJson) {
    WriteFileAtomically(path, ContentToJsonText(content));
  } else {
    ExportCsv(content, path);
  }
}

LibraryContent ImportContent(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return ImportCsv(path);
  Require(std::filesystem::is_regular_file(path, ec),
          path.string() + ": no such file or folder to import");
  return ContentFromJsonText(ReadFileText(path, "an exported library"), path.string());
}

}  // namespace expcap::library
