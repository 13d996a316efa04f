#include "expcap/batch/manifest.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "expcap/base/error.h"

namespace expcap::batch {
namespace {

// Splits one CSV record (RFC 4180 quoting, no line breaks inside fields).
std::vector<std::string> SplitCsv(const std::string& line, const std::string& where) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false, was_quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"' && field.empty() && !was_quoted) {
      quoted = was_quoted = true;
    } else if (c == ',') {
      fields.push_back(field);
      field.clear();
      was_quoted = false;
    } else {
      field += c;
    }
  }
  Require(!quoted, where + ": unterminated quoted field");
  fields.push_back(field);
  return fields;
}

std::string Trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

// Names become folder names under OUT/: no separators, no "..", nothing a shell would mangle.
void RequireName(const std::string& value, const std::string& what, const std::string& where) {
  Require(!value.empty(), where + ": " + what + " is empty");
  Require(value != "." && value != "..", where + ": " + what + " '" + value + "' is not a name");
  for (char c : value) {
    Require(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.',
            where + ": " + what + " '" + value +
                "' may hold only letters, digits, '_', '-' and '.' (it names a folder)");
  }
}

std::pair<int64_t, int64_t> ParseFrames(const std::string& text, const std::string& where) {
  const auto colon = text.find(':');
  try {
    Require(colon != std::string::npos, "");
    size_t used_a = 0, used_b = 0;
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    const long long first = std::stoll(a, &used_a), last = std::stoll(b, &used_b);
    Require(used_a == a.size() && used_b == b.size() && first >= 0 && last > first, "");
    return {first, last};
  } catch (const std::exception&) {
    throw Error(where + ": frames: expected A:B with 0 <= A < B (source frame indices), got '" +
                text + "'");
  }
}

void CheckNeutral(const std::string& text, const std::string& where) {
  if (text == "first" || text == "auto") return;
  const bool digits = !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c));
  });
  Require(digits, where + ": neutral: expected 'first', 'auto' or a source frame index, got '" +
                      text + "'");
}

std::vector<std::string> ParseTrackerOptions(const std::string& text, const std::string& where) {
  std::vector<std::string> words;
  std::istringstream in(text);
  std::string word;
  while (in >> word) words.push_back(word);
  static const std::set<std::string> kRefused = {"-o", "--output", "--csv", "--overlay",
                                                 "--init", "--no-autorotate", "-q", "--quiet"};
  for (size_t i = 0; i < words.size(); ++i) {
    std::string name = words[i];
    if (const auto eq = name.find('='); eq != std::string::npos) name = name.substr(0, eq);
    Require(!kRefused.count(name), where + ": tracker_options: " + name +
                                       " is set by the batch itself (see expcap batch --help)");
    if (i == 0) {
      Require(name.rfind("--", 0) == 0,
              where + ": tracker_options: expected `expcap track` options (--name value), got '" +
                  words[i] + "'");
    }
  }
  return words;
}

}  // namespace

std::string ManifestItem::OutputStem() const {
  return person + "/" + expression + "/" + video.stem().string();
}

namespace {

// `text` with control characters as '?' and at most `max` characters (then "...").
std::string OneLine(std::string_view text, size_t max = 300) {
  std::string out(text.substr(0, max));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  if (text.size() > max) out += "...";
  return out;
}

std::vector<ManifestItem> ReadManifestUnchecked(const std::filesystem::path& path) {
  std::ifstream in(path);
  Require(static_cast<bool>(in), "cannot read manifest " + path.string());
  const std::filesystem::path base = path.parent_path();  // "" for a manifest in the current folder
  const auto resolve = [&](const std::string& p) {
    return std::filesystem::path(p).is_absolute() || base.empty() ? std::filesystem::path(p)
                                                                  : base / p;
  };
  std::string line;
  int line_number = 0;
  std::map<std::string, size_t> column;  // name -> field index
  std::vector<ManifestItem> items;
  std::map<std::string, int> stems;  // OutputStem -> line
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (Trim(line).empty() || Trim(line)[0] == '#') continue;
    const std::string where = path.string() + ":" + std::to_string(line_number);
    std::vector<std::string> fields = SplitCsv(line, where);
    for (auto& f : fields) f = Trim(f);
    if (column.empty()) {
      static const std::set<std::string> kKnown = {"video",   "person", "expression",
                                                   "init",    "neutral", "frames",
                                                   "tracker_options"};
      for (size_t i = 0; i < fields.size(); ++i) {
        std::string name = fields[i];
        std::replace(name.begin(), name.end(), ' ', '_');
        Require(kKnown.count(name), where + ": unknown column '" + fields[i] +
                                        "' (video, person, expression, init, neutral, frames, "
                                        "tracker_options)");
        Require(!column.count(name), where + ": column '" + name + "' appears twice");
        column[name] = i;
      }
      for (const char* required : {"video", "person", "expression"}) {
        Require(column.count(required),
                where + ": the header lacks the column '" + std::string(required) +
                    "' (expected video,person,expression[,init,neutral,frames,tracker_options])");
      }
      continue;
    }
    Require(fields.size() <= column.size(),
            where + ": " + std::to_string(fields.size()) + " fields, but the header has " +
                std::to_string(column.size()));
    fields.resize(column.size());
    const auto get = [&](const char* name) -> std::string {
      const auto it = column.find(name);
      return it == column.end() ? std::string() : fields[it->second];
    };
    ManifestItem item;
    item.line = line_number;
    const std::string video = get("video");
    Require(!video.empty(), where + ": video is empty");
    item.video = resolve(video);
    item.person = get("person");
    item.expression = get("expression");
    RequireName(item.person, "person", where);
    RequireName(item.expression, "expression", where);
    if (const std::string init = get("init"); !init.empty() && init != "auto") {
      item.init = resolve(init);
    }
    if (const std::string neutral = get("neutral"); !neutral.empty()) {
      CheckNeutral(neutral, where);
      item.neutral = neutral;
    }
    if (const std::string frames = get("frames"); !frames.empty()) {
      item.frames = ParseFrames(frames, where);
    }
    item.tracker_options = ParseTrackerOptions(get("tracker_options"), where);
    const std::string stem = item.OutputStem();
    const auto [it, inserted] = stems.emplace(stem, line_number);
    Require(inserted, where + ": same person, expression and video name as line " +
                          std::to_string(it->second) + " (both would write OUT/" + stem + ".*)");
    items.push_back(std::move(item));
  }
  Require(in.eof(), "read error in manifest " + path.string());
  Require(!column.empty(), path.string() + ": empty manifest (expected a header line "
                                           "video,person,expression[,...])");
  return items;
}

}  // namespace

// Its errors echo the user's fields (an unknown column, a bad name); a field may hold a CR or other
// control characters (found by fuzz_batch_manifest), so every message is made one printable line
// here, once, rather than at each of the sites.
std::vector<ManifestItem> ReadManifest(const std::filesystem::path& path) {
  try {
    return ReadManifestUnchecked(path);
  } catch (const Error& e) {
    throw Error(OneLine(e.what()));
  }
}

void Shard::Check() const {
  Require(count >= 1 && index >= 0 && index < count,
          "--shard: expected I/N with 0 <= I < N, got " + std::to_string(index) + "/" +
              std::to_string(count));
}

Shard ParseShard(const std::string& text) {
  const auto slash = text.find('/');
  Shard s;
  try {
    Require(slash != std::string::npos, "");
    size_t used_i = 0, used_n = 0;
    const std::string i = text.substr(0, slash), n = text.substr(slash + 1);
    s.index = std::stoi(i, &used_i);
    s.count = std::stoi(n, &used_n);
    Require(used_i == i.size() && used_n == n.size(), "");
  } catch (const std::exception&) {
    // The value shortened and made printable (a CR of a Windows line): the error stays one line
    // (found by fuzz_batch_manifest).
    throw Error("--shard: expected I/N (e.g. 0/4), got '" + OneLine(text, 40) + "'");
  }
  s.Check();
  return s;
}

std::vector<ManifestItem> SelectShard(const std::vector<ManifestItem>& items, const Shard& shard) {
  shard.Check();
  std::vector<ManifestItem> out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (static_cast<int>(i % static_cast<size_t>(shard.count)) == shard.index) out.push_back(items[i]);
  }
  return out;
}

}  // namespace expcap::batch
