#include "expcap/landmarks/formats.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "text_fields.h"

namespace expcap::landmarks {
namespace {

using internal::FormatDouble;
using internal::ParseDouble;
using internal::ParseInt64;
using internal::Quote;
using internal::Split;
using internal::SplitWhitespace;
using internal::Trim;
using Json = nlohmann::json;

constexpr std::string_view kJsonFormatName = "expcap-shapes";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string ReadWholeFile(const std::filesystem::path& path) {
  std::string text = ReadFileText(path, "a points file");
  // A UTF-8 byte order mark (spreadsheet exports) is not part of the content.
  if (text.starts_with("\xEF\xBB\xBF")) text.erase(0, 3);
  return text;
}

std::string LowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool IsFinite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

// Lines of a text file, with the line break (\n or \r\n) removed. A final line break does not
// start another line.
std::vector<std::string_view> Lines(std::string_view text) {
  std::vector<std::string_view> lines = Split(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  for (auto& line : lines) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  }
  return lines;
}

// Checks shared by every writer, so that no writer produces a file its reader refuses. `k` is the
// frame's position in the file; `seen` holds the indices written before it (not updated here).
void CheckFrameWritable(const FrameRecord& f, size_t k, const FrameIndexSet& seen,
                        const std::filesystem::path& path) {
  const std::string where = path.string() + ": cannot write frames[" + std::to_string(k) +
                            "] (frame " + std::to_string(f.frame_index) + "): ";
  if (f.frame_index < 0) throw Error(where + "negative frame index");
  if (seen.Contains(f.frame_index)) throw Error(where + "duplicate frame index");
  if (!std::isfinite(f.timestamp_s)) throw Error(where + "timestamp is not finite");
  if (!std::isfinite(f.confidence) || f.confidence < 0.0 || f.confidence > 1.0) {
    throw Error(where + "confidence " + FormatDouble(f.confidence) + " outside [0, 1]");
  }
  if (f.success) {
    for (int i = 0; i < kNumPoints; ++i) {
      if (!IsFinite(f.shape[i])) {
        throw Error(where + "point " + std::to_string(i) +
                    " is not finite in a frame marked successful");
      }
    }
  }
  if (!f.point_confidence.empty() &&
      f.point_confidence.size() != static_cast<size_t>(kNumPoints)) {
    throw Error(where + "point_confidence has " + std::to_string(f.point_confidence.size()) +
                " values, expected " + std::to_string(kNumPoints));
  }
  for (double c : f.point_confidence) {
    if (!std::isfinite(c)) throw Error(where + "point_confidence value is not finite");
  }
  if (f.stabilized_from_image && !f.stabilized_from_image->allFinite()) {
    throw Error(where + "stabilized_from_image is not finite");
  }
}

void CheckSequenceWritable(const ShapeSequence& sequence, const std::filesystem::path& path) {
  FrameIndexSet seen;
  for (size_t k = 0; k < sequence.frames.size(); ++k) {
    CheckFrameWritable(sequence.frames[k], k, seen, path);
    seen.Insert(sequence.frames[k].frame_index);
  }
}

[[noreturn]] void FailWrite(const std::filesystem::path& path) {
  throw Error("cannot write " + path.string() + ": write failed (disk full?)");
}

// ---------------------------------------------------------------------------------------------
// JSON

// Location of a value inside the JSON document, for error messages: the frame (its position and,
// once known, its "frame" number) and the field path inside it.
struct JsonWhere {
  const std::filesystem::path* path;
  std::string frame_context;  // e.g. "frames[3] (frame 17)", empty for top-level fields

  [[noreturn]] void Fail(const std::string& field, const std::string& problem) const {
    std::string msg = path->string() + ": ";
    if (!frame_context.empty()) msg += frame_context + ": ";
    msg += "field " + field + ": " + problem;
    throw Error(msg);
  }
};

std::string JsonTypeName(const Json& j) { return j.type_name(); }

const Json& JsonRequire(const Json& object, const std::string& key, const JsonWhere& where,
                        const std::string& prefix = "") {
  auto it = object.find(key);
  if (it == object.end()) where.Fail(prefix + key, "missing");
  return *it;
}

double JsonNumber(const Json& j, const JsonWhere& where, const std::string& field) {
  if (!j.is_number()) where.Fail(field, "expected a number, got " + JsonTypeName(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) where.Fail(field, "not finite");
  return v;
}

std::string JsonString(const Json& j, const JsonWhere& where, const std::string& field) {
  if (!j.is_string()) where.Fail(field, "expected a string, got " + JsonTypeName(j));
  return j.get<std::string>();
}

int64_t JsonInteger(const Json& j, const JsonWhere& where, const std::string& field) {
  if (!j.is_number_integer()) where.Fail(field, "expected an integer, got " + Quote(j.dump()));
  return j.get<int64_t>();
}

// A point is [x, y]; in an unsuccessful frame it, or either coordinate, may be null (= NaN).
Eigen::Vector2d JsonPoint(const Json& j, bool success, const JsonWhere& where,
                          const std::string& field) {
  if (j.is_null()) {
    if (success) where.Fail(field, "null point in a frame marked successful");
    return {kNaN, kNaN};
  }
  if (!j.is_array() || j.size() != 2) {
    where.Fail(field, "expected [x, y], got " + Quote(j.dump()));
  }
  Eigen::Vector2d p;
  for (int c = 0; c < 2; ++c) {
    const Json& v = j[static_cast<size_t>(c)];
    const std::string sub = field + "[" + std::to_string(c) + "]";
    if (v.is_null() && !success) {
      p[c] = kNaN;
    } else if (!v.is_number()) {
      where.Fail(sub, "expected a number, got " + JsonTypeName(v));
    } else {
      p[c] = v.get<double>();
      if (success && !std::isfinite(p[c])) {
        where.Fail(sub, "not finite in a frame marked successful");
      }
    }
  }
  return p;
}

FrameRecord JsonFrame(const Json& j, size_t position, const std::filesystem::path& path) {
  JsonWhere where{&path, "frames[" + std::to_string(position) + "]"};
  if (!j.is_object()) where.Fail("frames[" + std::to_string(position) + "]", "expected an object");
  FrameRecord f;
  f.frame_index = JsonInteger(JsonRequire(j, "frame", where), where, "frame");
  where.frame_context += " (frame " + std::to_string(f.frame_index) + ")";
  if (f.frame_index < 0) where.Fail("frame", "negative frame index");
  f.timestamp_s = JsonNumber(JsonRequire(j, "timestamp", where), where, "timestamp");
  const Json& success = JsonRequire(j, "success", where);
  if (!success.is_boolean()) {
    where.Fail("success", "expected true or false, got " + Quote(success.dump()));
  }
  f.success = success.get<bool>();
  f.confidence = JsonNumber(JsonRequire(j, "confidence", where), where, "confidence");
  if (f.confidence < 0.0 || f.confidence > 1.0) {
    where.Fail("confidence", "value " + FormatDouble(f.confidence) + " outside [0, 1]");
  }

  const Json& points = JsonRequire(j, "points", where);
  if (points.is_null()) {
    if (f.success) where.Fail("points", "null in a frame marked successful");
  } else {
    if (!points.is_array()) where.Fail("points", "expected an array, got " + JsonTypeName(points));
    if (points.size() != static_cast<size_t>(kNumPoints)) {
      where.Fail("points", "has " + std::to_string(points.size()) + " points, expected " +
                               std::to_string(kNumPoints));
    }
    for (int i = 0; i < kNumPoints; ++i) {
      f.shape[i] = JsonPoint(points[static_cast<size_t>(i)], f.success, where,
                             "points[" + std::to_string(i) + "]");
    }
  }

  if (auto it = j.find("point_confidence"); it != j.end() && !it->is_null()) {
    if (!it->is_array() || it->size() != static_cast<size_t>(kNumPoints)) {
      where.Fail("point_confidence", "expected an array of " + std::to_string(kNumPoints) +
                                         " numbers");
    }
    f.point_confidence.reserve(kNumPoints);
    for (size_t i = 0; i < it->size(); ++i) {
      f.point_confidence.push_back(
          JsonNumber((*it)[i], where, "point_confidence[" + std::to_string(i) + "]"));
    }
  }

  if (auto it = j.find("stabilized_from_image"); it != j.end() && !it->is_null()) {
    const Json& t = *it;
    if (!t.is_array() || t.size() != 2 || !t[0].is_array() || t[0].size() != 3 ||
        !t[1].is_array() || t[1].size() != 3) {
      where.Fail("stabilized_from_image", "expected [[a,b,c],[d,e,f]]");
    }
    Affine2d a;
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 3; ++c) {
        a(r, c) = JsonNumber(t[static_cast<size_t>(r)][static_cast<size_t>(c)], where,
                             "stabilized_from_image[" + std::to_string(r) + "][" +
                                 std::to_string(c) + "]");
      }
    }
    f.stabilized_from_image = a;
  }
  return f;
}

void CheckCoordinateFrame(const std::string& frame, const std::function<void(std::string)>& fail) {
  if (frame != "image" && frame != "canonical") {
    fail("unknown coordinate frame " + Quote(frame) + " (expected \"image\" or \"canonical\")");
  }
}

SequenceMetadata JsonMetadata(const Json& j, const JsonWhere& where) {
  SequenceMetadata meta;
  if (!j.is_object()) where.Fail("metadata", "expected an object, got " + JsonTypeName(j));
  auto str = [&](const char* key, std::string& out) {
    if (auto it = j.find(key); it != j.end()) out = JsonString(*it, where, std::string("metadata.") + key);
  };
  str("source", meta.source);
  str("source_sha256", meta.source_sha256);
  str("coordinate_frame", meta.coordinate_frame);
  str("generator", meta.generator);
  if (auto it = j.find("fps"); it != j.end()) {
    meta.fps = JsonNumber(*it, where, "metadata.fps");
    if (meta.fps < 0) where.Fail("metadata.fps", "negative");
  }
  auto dim = [&](const char* key, int& out) {
    if (auto it = j.find(key); it != j.end()) {
      const int64_t v = JsonInteger(*it, where, std::string("metadata.") + key);
      if (v < 0 || v > std::numeric_limits<int>::max()) {
        where.Fail(std::string("metadata.") + key, "out of range");
      }
      out = static_cast<int>(v);
    }
  };
  dim("width", meta.width);
  dim("height", meta.height);
  if (auto it = j.find("settings"); it != j.end() && !it->is_null()) meta.settings_json = it->dump();
  CheckCoordinateFrame(meta.coordinate_frame,
                       [&](const std::string& problem) { where.Fail("metadata.coordinate_frame", problem); });
  return meta;
}

// ---------------------------------------------------------------------------------------------
// Track CSV

std::vector<std::string> CsvHeader() {
  std::vector<std::string> h = {"frame", "timestamp", "confidence", "success"};
  for (int i = 0; i < kNumPoints; ++i) h.push_back("x_" + std::to_string(i));
  for (int i = 0; i < kNumPoints; ++i) h.push_back("y_" + std::to_string(i));
  return h;
}

[[noreturn]] void CsvFail(const std::string& at, const std::string& column,
                          const std::string& problem, std::string_view value) {
  throw Error(at + "field " + column + ": " + problem + " " + Quote(value));
}

// ---------------------------------------------------------------------------------------------
// .pts

[[noreturn]] void PtsFail(const std::filesystem::path& path, size_t line, const std::string& msg) {
  throw Error(path.string() + ":" + std::to_string(line) + ": " + msg);
}

std::vector<Eigen::Vector2d> ParsePts(const std::filesystem::path& path, std::string_view text) {
  const std::vector<std::string_view> lines = Lines(text);
  size_t i = 0;
  auto skip_blank = [&] {
    while (i < lines.size() && Trim(lines[i]).empty()) ++i;
  };
  // "key: value" header lines until "{".
  std::optional<int64_t> n_points;
  bool saw_version = false;
  skip_blank();
  while (true) {
    if (i >= lines.size()) {
      PtsFail(path, lines.size(), "truncated: expected \"{\" to open the point list");
    }
    const std::string_view line = Trim(lines[i]);
    if (line == "{") break;
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos) {
      PtsFail(path, i + 1, "expected \"version: 1\", \"n_points: N\" or \"{\", got " + Quote(line));
    }
    const std::string_view key = Trim(line.substr(0, colon));
    const std::string_view value = Trim(line.substr(colon + 1));
    if (key == "version") {
      const auto v = ParseDouble(value);
      if (!v || *v != 1.0) PtsFail(path, i + 1, "field version: unsupported " + Quote(value));
      saw_version = true;
    } else if (key == "n_points") {
      n_points = ParseInt64(value);
      if (!n_points || *n_points <= 0) {
        PtsFail(path, i + 1, "field n_points: not a positive integer " + Quote(value));
      }
    } else {
      PtsFail(path, i + 1, "unknown header field " + Quote(key));
    }
    ++i;
    skip_blank();
  }
  if (!saw_version) PtsFail(path, i + 1, "field version: missing before \"{\"");
  if (!n_points) PtsFail(path, i + 1, "field n_points: missing before \"{\"");
  ++i;  // past "{"

  std::vector<Eigen::Vector2d> points;
  // Not more than the lines left can hold: a damaged header claiming 10^11 points must give the
  // "truncated" error below, not an allocation of terabytes (found by fuzz_pts).
  points.reserve(std::min(static_cast<size_t>(*n_points), lines.size() - i));
  while (true) {
    if (i >= lines.size()) {
      PtsFail(path, lines.size(), "truncated: " + std::to_string(points.size()) + " of " +
                                      std::to_string(*n_points) + " points and no closing \"}\"");
    }
    const std::string_view line = Trim(lines[i]);
    if (line == "}") break;
    const size_t k = points.size();
    if (static_cast<int64_t>(k) >= *n_points) {
      PtsFail(path, i + 1, "more points than n_points " + std::to_string(*n_points) +
                               " (expected \"}\")");
    }
    const auto fields = SplitWhitespace(line);
    if (fields.size() != 2) {
      PtsFail(path, i + 1, "point " + std::to_string(k) + ": expected \"x y\", got " + Quote(line));
    }
    Eigen::Vector2d p;
    for (int c = 0; c < 2; ++c) {
      const std::string field = "point " + std::to_string(k) + (c == 0 ? " x" : " y");
      const auto v = ParseDouble(fields[static_cast<size_t>(c)]);
      if (!v) PtsFail(path, i + 1, field + ": not a number " + Quote(fields[static_cast<size_t>(c)]));
      if (!std::isfinite(*v)) PtsFail(path, i + 1, field + ": not finite " + Quote(fields[static_cast<size_t>(c)]));
      p[c] = *v;
    }
    points.push_back(p);
    ++i;
  }
  if (static_cast<int64_t>(points.size()) != *n_points) {
    PtsFail(path, i + 1, "n_points says " + std::to_string(*n_points) + " but the list has " +
                             std::to_string(points.size()) + " points");
  }
  ++i;
  skip_blank();
  if (i < lines.size()) PtsFail(path, i + 1, "unexpected text after \"}\": " + Quote(Trim(lines[i])));
  return points;
}

}  // namespace

// =============================================================================================

ShapeSequence ReadSequenceJson(const std::filesystem::path& path) {
  const std::string text = ReadWholeFile(path);
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::exception& e) {  // parse_error, or out_of_range 406 (a number beyond double)
    // nlohmann's message carries the line and column ("... at line 3, column 7: ...").
    throw Error(path.string() + ": not valid JSON (truncated or corrupt): " + e.what());
  }
  const JsonWhere top{&path, ""};
  if (!doc.is_object()) top.Fail("(top level)", "expected an object, got " + JsonTypeName(doc));
  const std::string format = JsonString(JsonRequire(doc, "format", top), top, "format");
  if (format != kJsonFormatName) {
    top.Fail("format", "is " + Quote(format) + ", expected \"" + std::string(kJsonFormatName) + "\"");
  }
  const int64_t version = JsonInteger(JsonRequire(doc, "version", top), top, "version");
  if (version > kJsonFormatVersion) {
    top.Fail("version", "file has version " + std::to_string(version) +
                            ", written by a newer expcap; this build reads up to version " +
                            std::to_string(kJsonFormatVersion));
  }
  if (version < 1) top.Fail("version", "invalid version " + std::to_string(version));
  const std::string scheme = JsonString(JsonRequire(doc, "scheme", top), top, "scheme");
  if (scheme != kSchemeName) {
    top.Fail("scheme", "is " + Quote(scheme) + ", expected \"" + std::string(kSchemeName) + "\"");
  }

  ShapeSequence seq;
  seq.meta = JsonMetadata(JsonRequire(doc, "metadata", top), top);
  seq.meta.scheme = scheme;
  const Json& frames = JsonRequire(doc, "frames", top);
  if (!frames.is_array()) top.Fail("frames", "expected an array, got " + JsonTypeName(frames));
  seq.frames.reserve(frames.size());
  std::set<int64_t> seen;
  for (size_t k = 0; k < frames.size(); ++k) {
    seq.frames.push_back(JsonFrame(frames[k], k, path));
    if (!seen.insert(seq.frames.back().frame_index).second) {
      JsonWhere{&path, "frames[" + std::to_string(k) + "]"}.Fail(
          "frame", "duplicate frame index " + std::to_string(seq.frames.back().frame_index));
    }
  }
  return seq;
}

namespace {

// The JSON header up to and including the opening of the frame list; throws Error for metadata
// the reader would refuse.
std::string JsonHeader(const SequenceMetadata& m, const std::filesystem::path& path) {
  if (m.scheme != kSchemeName) {
    throw Error(path.string() + ": cannot write scheme " + Quote(m.scheme) + ", only \"" +
                std::string(kSchemeName) + "\"");
  }
  CheckCoordinateFrame(m.coordinate_frame, [&](const std::string& problem) {
    throw Error(path.string() + ": cannot write: " + problem);
  });

  Json meta = Json::object();
  meta["source"] = m.source;
  meta["source_sha256"] = m.source_sha256;
  meta["fps"] = m.fps;
  meta["width"] = m.width;
  meta["height"] = m.height;
  meta["coordinate_frame"] = m.coordinate_frame;
  meta["generator"] = m.generator;
  if (!m.settings_json.empty()) {
    try {
      meta["settings"] = Json::parse(m.settings_json);
    } catch (const Json::exception& e) {  // parse_error, or out_of_range 406 (a number beyond double)
      throw Error(path.string() + ": cannot write: metadata settings_json is not valid JSON: " +
                  e.what());
    }
  }
  // Header fields first, then one frame a line: readable, diffable and a fraction of the size of
  // fully indented JSON.
  return "{\n \"format\": " + Json(kJsonFormatName).dump() +
         ",\n \"version\": " + std::to_string(kJsonFormatVersion) +
         ",\n \"scheme\": " + Json(m.scheme).dump() + ",\n \"metadata\": " + meta.dump() +
         ",\n \"frames\": [";
}

// One frame as one line of JSON. nlohmann writes doubles in their shortest round-trip form, so
// values survive exactly.
std::string JsonFrameLine(const FrameRecord& f) {
  Json jf = Json::object();
  jf["frame"] = f.frame_index;
  jf["timestamp"] = f.timestamp_s;
  jf["success"] = f.success;
  jf["confidence"] = f.confidence;
  bool any_point = false;
  Json points = Json::array();
  for (int i = 0; i < kNumPoints; ++i) {
    // JSON has no NaN/inf: a non-finite coordinate (only allowed when success is false)
    // becomes null.
    Json p = Json::array();
    for (int c = 0; c < 2; ++c) {
      const double v = f.shape[i][c];
      if (std::isfinite(v)) {
        p.push_back(v);
        any_point = true;
      } else {
        p.push_back(nullptr);
      }
    }
    points.push_back(std::move(p));
  }
  jf["points"] = any_point ? std::move(points) : Json(nullptr);
  if (!f.point_confidence.empty()) jf["point_confidence"] = f.point_confidence;
  if (f.stabilized_from_image) {
    const Affine2d& a = *f.stabilized_from_image;
    jf["stabilized_from_image"] = {{a(0, 0), a(0, 1), a(0, 2)}, {a(1, 0), a(1, 1), a(1, 2)}};
  }
  return jf.dump();
}

}  // namespace

bool FrameIndexSet::Contains(int64_t index) const {
  auto next = runs_.upper_bound(index);  // first run starting after `index`
  if (next == runs_.begin()) return false;
  return index <= std::prev(next)->second;
}

bool FrameIndexSet::Insert(int64_t index) {
  auto next = runs_.upper_bound(index);
  if (next != runs_.begin()) {
    auto prev = std::prev(next);
    if (index <= prev->second) return false;
    if (index == prev->second + 1) {  // extends the run before; may join the one after
      prev->second = index;
      if (next != runs_.end() && next->first == index + 1) {
        prev->second = next->second;
        runs_.erase(next);
      }
      return true;
    }
  }
  if (next != runs_.end() && next->first == index + 1) {  // extends the run after downwards
    const int64_t last = next->second;
    runs_.erase(next);
    runs_.emplace(index, last);
    return true;
  }
  runs_.emplace(index, index);
  return true;
}

SequenceJsonWriter::SequenceJsonWriter(const std::filesystem::path& path,
                                       const SequenceMetadata& meta)
    : path_(path) {
  const std::string header = JsonHeader(meta, path_);  // validate before creating any file
  out_ = std::make_unique<AtomicFileWriter>(path_);
  out_->stream() << header;
}

SequenceJsonWriter::~SequenceJsonWriter() = default;  // AtomicFileWriter discards if uncommitted

void SequenceJsonWriter::Append(const FrameRecord& frame) {
  if (!out_) throw Error(path_.string() + ": cannot append a frame after Commit()");
  CheckFrameWritable(frame, static_cast<size_t>(frames_written_), seen_, path_);
  const std::string line = JsonFrameLine(frame);
  std::ostream& os = out_->stream();
  os << (frames_written_ == 0 ? "\n  " : ",\n  ") << line;
  if (!os) FailWrite(path_);
  seen_.Insert(frame.frame_index);
  ++frames_written_;
}

void SequenceJsonWriter::Commit() {
  if (!out_) throw Error(path_.string() + ": Commit() called twice");
  out_->stream() << "\n ]\n}\n";
  out_->Commit();
  out_.reset();
}

void WriteSequenceJson(const ShapeSequence& sequence, const std::filesystem::path& path) {
  CheckSequenceWritable(sequence, path);  // frames first, as before streaming existed
  SequenceJsonWriter writer(path, sequence.meta);
  for (const FrameRecord& f : sequence.frames) writer.Append(f);
  writer.Commit();
}

ShapeSequence ReadTrackCsv(const std::filesystem::path& path) {
  const std::string text = ReadWholeFile(path);
  const std::vector<std::string_view> lines = Lines(text);
  const std::string file = path.string();
  if (lines.empty()) throw Error(file + ":1: empty file, expected the header line");
  const std::vector<std::string> header = CsvHeader();
  const auto head = Split(lines[0], ',');
  if (!head.empty() && Trim(head[0]) == "image") {
    // The still-image CSV of `expcap landmarks` (image,success,x_0..): one row an image, no
    // frame index or time, so it is not a track.
    throw Error(file + ":1: an image landmarks CSV (image,success,...), not a track CSV "
                "(frame,timestamp,confidence,success,...)");
  }
  if (head.size() != header.size()) {
    // Coordinates come in x/y pairs after the 4 leading columns: say how many points that is,
    // the usual mistake being a 58- or 68-point file.
    const std::string points =
        head.size() > 4 && (head.size() - 4) % 2 == 0
            ? ", i.e. " + std::to_string((head.size() - 4) / 2) + " points instead of " +
                  std::to_string(kNumPoints)
            : std::string();
    throw Error(file + ":1: header has " + std::to_string(head.size()) + " columns" + points +
                ", expected " + std::to_string(header.size()) + " (frame,timestamp,confidence,success,x_0..x_" +
                std::to_string(kNumPoints - 1) + ",y_0..y_" + std::to_string(kNumPoints - 1) + ")");
  }
  for (size_t c = 0; c < header.size(); ++c) {
    if (Trim(head[c]) != header[c]) {
      throw Error(file + ":1: header column " + std::to_string(c + 1) + " is " + Quote(Trim(head[c])) +
                  ", expected '" + header[c] + "'");
    }
  }

  ShapeSequence seq;
  std::set<int64_t> seen;
  for (size_t li = 1; li < lines.size(); ++li) {
    const std::string at = file + ":" + std::to_string(li + 1) + ": ";
    const auto fields = Split(lines[li], ',');
    if (fields.size() != header.size()) {
      throw Error(at + "row has " + std::to_string(fields.size()) + " columns, expected " +
                  std::to_string(header.size()) + (li + 1 == lines.size() ? " (truncated file?)" : ""));
    }
    auto field = [&](size_t c) { return Trim(fields[c]); };
    auto fail = [&](size_t c, const std::string& problem) { CsvFail(at, header[c], problem, field(c)); };
    FrameRecord f;
    const auto frame = ParseInt64(field(0));
    if (!frame) fail(0, "not an integer");
    if (*frame < 0) fail(0, "negative frame index");
    if (!seen.insert(*frame).second) fail(0, "duplicate frame index");
    f.frame_index = *frame;
    const auto ts = ParseDouble(field(1));
    if (!ts) fail(1, "not a number");
    if (!std::isfinite(*ts)) fail(1, "not finite");
    f.timestamp_s = *ts;
    const auto conf = ParseDouble(field(2));
    if (!conf) fail(2, "not a number");
    if (!std::isfinite(*conf) || *conf < 0.0 || *conf > 1.0) fail(2, "outside [0, 1]");
    f.confidence = *conf;
    if (field(3) == "1") {
      f.success = true;
    } else if (field(3) == "0") {
      f.success = false;
    } else {
      fail(3, "expected 0 or 1, got");
    }
    for (int i = 0; i < kNumPoints; ++i) {
      for (int c = 0; c < 2; ++c) {
        const size_t col = 4 + static_cast<size_t>(c * kNumPoints + i);
        const std::string_view v = field(col);
        if (v.empty() && !f.success) {
          f.shape[i][c] = kNaN;
          continue;
        }
        const auto value = ParseDouble(v);
        if (!value) fail(col, v.empty() ? "empty in a row with success=1" : "not a number");
        if (f.success && !std::isfinite(*value)) fail(col, "not finite in a row with success=1:");
        f.shape[i][c] = *value;
      }
    }
    seq.frames.push_back(std::move(f));
  }
  return seq;
}

TrackCsvWriter::TrackCsvWriter(const std::filesystem::path& path)
    : path_(path), out_(std::make_unique<AtomicFileWriter>(path)) {
  const std::vector<std::string> header = CsvHeader();
  std::string line;
  for (size_t c = 0; c < header.size(); ++c) {
    if (c) line += ',';
    line += header[c];
  }
  out_->stream() << line << '\n';
}

TrackCsvWriter::~TrackCsvWriter() = default;  // AtomicFileWriter discards if uncommitted

void TrackCsvWriter::Append(const FrameRecord& f) {
  if (!out_) throw Error(path_.string() + ": cannot append a frame after Commit()");
  CheckFrameWritable(f, static_cast<size_t>(frames_written_), seen_, path_);
  std::string out = std::to_string(f.frame_index);
  out += ',' + FormatDouble(f.timestamp_s);
  out += ',' + FormatDouble(f.confidence);
  out += f.success ? ",1" : ",0";
  for (int c = 0; c < 2; ++c) {
    for (int i = 0; i < kNumPoints; ++i) {
      out += ',';
      // NaN (no data, only in unsuccessful rows) is written as an empty field.
      const double v = f.shape[i][c];
      if (!std::isnan(v)) out += FormatDouble(v);
    }
  }
  out += '\n';
  std::ostream& os = out_->stream();
  os << out;
  if (!os) FailWrite(path_);
  seen_.Insert(f.frame_index);
  ++frames_written_;
}

void TrackCsvWriter::Commit() {
  if (!out_) throw Error(path_.string() + ": Commit() called twice");
  out_->Commit();
  out_.reset();
}

void WriteTrackCsv(const ShapeSequence& sequence, const std::filesystem::path& path) {
  CheckSequenceWritable(sequence, path);
  TrackCsvWriter writer(path);
  for (const FrameRecord& f : sequence.frames) writer.Append(f);
  writer.Commit();
}

std::vector<Eigen::Vector2d> ReadPtsRaw(const std::filesystem::path& path) {
  return ParsePts(path, ReadWholeFile(path));
}

void WritePtsRaw(const std::vector<Eigen::Vector2d>& points, const std::filesystem::path& path) {
  if (points.empty()) throw Error(path.string() + ": cannot write a .pts file with no points");
  std::string out = "version: 1\nn_points: " + std::to_string(points.size()) + "\n{\n";
  for (size_t k = 0; k < points.size(); ++k) {
    if (!IsFinite(points[k])) {
      throw Error(path.string() + ": cannot write: point " + std::to_string(k) + " is not finite");
    }
    out += FormatDouble(points[k].x()) + ' ' + FormatDouble(points[k].y()) + '\n';
  }
  out += "}\n";
  WriteFileAtomically(path, out);
}

Shape ShapeFromIbug68(const std::vector<Eigen::Vector2d>& ibug68) {
  if (ibug68.size() != static_cast<size_t>(kNumIbugPoints)) {
    throw Error("expected " + std::to_string(kNumIbugPoints) + " iBUG points, got " +
                std::to_string(ibug68.size()));
  }
  Shape shape;
  for (int i = 0; i < kNumPoints; ++i) shape[i] = ibug68[static_cast<size_t>(ToIbug68(i))];
  return shape;
}

Shape ReadPts(const std::filesystem::path& path) {
  const std::vector<Eigen::Vector2d> raw = ReadPtsRaw(path);
  if (raw.size() == static_cast<size_t>(kNumIbugPoints)) return ShapeFromIbug68(raw);
  if (raw.size() == static_cast<size_t>(kNumPoints)) {
    Shape shape;
    for (int i = 0; i < kNumPoints; ++i) shape[i] = raw[static_cast<size_t>(i)];
    return shape;
  }
  throw Error(path.string() + ": field n_points: " + std::to_string(raw.size()) +
              " points, expected " + std::to_string(kNumIbugPoints) + " (iBUG) or " +
              std::to_string(kNumPoints) + " (expcap)");
}

void WritePts(const Shape& shape, const std::filesystem::path& path) {
  WritePtsRaw(std::vector<Eigen::Vector2d>(shape.points.begin(), shape.points.end()), path);
}

ShapeSequence ReadAnyPoints(const std::filesystem::path& path) {
  const std::string ext = LowerExtension(path);
  if (ext == ".json") return ReadSequenceJson(path);
  if (ext == ".csv") return ReadTrackCsv(path);
  if (ext == ".pts") {
    ShapeSequence seq;
    seq.meta.source = path.string();
    FrameRecord f;
    f.frame_index = 0;
    f.timestamp_s = 0.0;
    f.success = true;
    f.confidence = 1.0;
    f.shape = ReadPts(path);
    seq.frames.push_back(std::move(f));
    return seq;
  }
  throw Error(path.string() + ": unknown points file type " + Quote(ext) +
              " (expected .json, .csv or .pts)");
}

void WriteAnyPoints(const ShapeSequence& sequence, const std::filesystem::path& path) {
  const std::string ext = LowerExtension(path);
  if (ext == ".json") return WriteSequenceJson(sequence, path);
  if (ext == ".csv") return WriteTrackCsv(sequence, path);
  throw Error(path.string() + ": cannot write points file type " + Quote(ext) +
              " (expected .json or .csv)");
}

Shape ReadFirstShape(const std::filesystem::path& path) {
  const ShapeSequence seq = ReadAnyPoints(path);
  for (const FrameRecord& f : seq.frames) {
    if (!f.success) continue;
    if (!f.shape.AllFinite()) {
      throw Error(path.string() + ": frame " + std::to_string(f.frame_index) +
                  " has non-finite points");
    }
    return f.shape;
  }
  throw Error(path.string() + ": no successful frame (" + std::to_string(seq.frames.size()) +
              " frames, none with success)");
}

}  // namespace expcap::landmarks
