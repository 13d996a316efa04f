#include "expcap/landmarks/image_landmarks.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "text_fields.h"

namespace expcap::landmarks {
namespace {

using internal::FormatDouble;
using internal::ParseDouble;
using internal::Quote;
using internal::Split;
using internal::Trim;

std::string ReadAll(const std::filesystem::path& path) {
  return ReadFileText(path, "a landmarks CSV");
}

std::vector<std::string> Header() {
  std::vector<std::string> h = {"image", "success"};
  for (int i = 0; i < kNumPoints; ++i) h.push_back("x_" + std::to_string(i));
  for (int i = 0; i < kNumPoints; ++i) h.push_back("y_" + std::to_string(i));
  return h;
}

// Splits one CSV record whose first field may be quoted; the others never are.
std::vector<std::string> SplitRecord(std::string_view line, const std::string& at) {
  std::vector<std::string> out;
  size_t pos = 0;
  if (!line.empty() && line[0] == '"') {
    std::string first;
    size_t i = 1;
    for (;; ++i) {
      Require(i < line.size(), at + "field image: unterminated quote");
      if (line[i] == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          first += '"';
          ++i;
        } else {
          break;
        }
      } else {
        first += line[i];
      }
    }
    out.push_back(first);
    pos = i + 1;
    Require(pos >= line.size() || line[pos] == ',', at + "field image: text after the closing quote");
    if (pos >= line.size()) return out;
    ++pos;
  } else {
    const size_t comma = line.find(',');
    out.emplace_back(line.substr(0, comma));
    if (comma == std::string_view::npos) return out;
    pos = comma + 1;
  }
  for (std::string_view f : Split(line.substr(pos), ',')) out.emplace_back(f);
  return out;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace

bool IsLandmarksCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string first;
  if (!in || !std::getline(in, first)) return false;
  return first.rfind("image,", 0) == 0;
}

std::vector<ImageLandmarks> ReadLandmarksCsv(const std::filesystem::path& path) {
  const std::string text = ReadAll(path);
  const std::string file = path.string();
  std::vector<std::string_view> lines;
  for (std::string_view rest = text; !rest.empty();) {
    const size_t nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    if (!Trim(line).empty()) lines.push_back(line);
    if (nl == std::string_view::npos) break;
    rest = rest.substr(nl + 1);
  }
  Require(!lines.empty(), file + ":1: empty file, expected the header image,success,x_0,...");
  const std::vector<std::string> header = Header();
  const auto head = Split(lines[0], ',');
  Require(head.size() == header.size(),
          file + ":1: header has " + std::to_string(head.size()) + " columns, expected " +
              std::to_string(header.size()) + " (image,success,x_0..x_58,y_0..y_58)");
  for (size_t c = 0; c < header.size(); ++c) {
    Require(Trim(head[c]) == header[c], file + ":1: header column " + std::to_string(c + 1) +
                                            " is " + Quote(Trim(head[c])) + ", expected '" +
                                            header[c] + "'");
  }
  std::vector<ImageLandmarks> rows;
  for (size_t li = 1; li < lines.size(); ++li) {
    const std::string at = file + ":" + std::to_string(li + 1) + ": ";
    const auto fields = SplitRecord(lines[li], at);
    Require(fields.size() == header.size(),
            at + "row has " + std::to_string(fields.size()) + " columns, expected " +
                std::to_string(header.size()) + (li + 1 == lines.size() ? " (truncated file?)" : ""));
    ImageLandmarks row;
    row.image = fields[0];
    const std::string_view s = Trim(fields[1]);
    Require(s == "0" || s == "1", at + "field success: expected 0 or 1, got " + Quote(s));
    row.success = s == "1";
    if (row.success) {
      for (int axis = 0; axis < 2; ++axis) {
        for (int i = 0; i < kNumPoints; ++i) {
          const size_t c = 2 + static_cast<size_t>(axis * kNumPoints + i);
          const auto v = ParseDouble(Trim(fields[c]));
          Require(v.has_value(), at + "field " + header[c] + ": not a number " + Quote(Trim(fields[c])));
          Require(std::isfinite(*v), at + "field " + header[c] + ": not finite");
          row.shape[i][axis] = *v;
        }
      }
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

void WriteLandmarksCsv(const std::vector<ImageLandmarks>& rows, const std::filesystem::path& path) {
  std::ostringstream out;
  const auto header = Header();
  for (size_t c = 0; c < header.size(); ++c) out << (c ? "," : "") << header[c];
  out << "\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    const auto& row = rows[r];
    Require(!row.success || row.shape.AllFinite(),
            path.string() + ": row " + std::to_string(r) + " (" + row.image +
                ") is a success with a non-finite point");
    out << CsvField(row.image) << "," << (row.success ? 1 : 0);
    for (int axis = 0; axis < 2; ++axis) {
      for (int i = 0; i < kNumPoints; ++i) {
        out << ",";
        if (row.success) out << FormatDouble(row.shape[i][axis]);
      }
    }
    out << "\n";
  }
  WriteFileAtomically(path, out.str());
}

}  // namespace expcap::landmarks
