// The mouth population at a caricature's intensity (population.h; paper 5.1 (1)).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>

#include "expcap/base/atomic_file.h"
#include "expcap/base/data_path.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "expcap/speech/population.h"

namespace expcap::speech {
namespace {

constexpr const char* kFormat = "expcap-mouth-population";
constexpr const char* kDefaultFile = "mouth_population.json";

double Round(double v, int digits) {
  if (digits <= 0 || !std::isfinite(v) || v == 0.0) return v;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return std::strtod(buf, nullptr);
}

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

const nlohmann::json& Member(const nlohmann::json& j, const std::string& key, const std::string& where) {
  Require(j.is_object(), where + ": expected an object");
  const auto it = j.find(key);
  Require(it != j.end(), where + "." + key + ": missing");
  return *it;
}

double Number(const nlohmann::json& j, const std::string& key, const std::string& where) {
  const auto& v = Member(j, key, where);
  Require(v.is_number(), where + "." + key + ": expected a number");
  const double x = v.get<double>();
  Require(std::isfinite(x), where + "." + key + ": not finite");
  return x;
}

std::vector<double> Grid(const nlohmann::json& j, const std::string& key, const std::string& where) {
  const auto& v = Member(j, key, where);
  Require(v.is_array() && !v.empty() && v.size() <= 64, where + "." + key + ": expected 1 to 64 intensities");
  std::vector<double> out;
  for (size_t i = 0; i < v.size(); ++i) {
    Require(v[i].is_number(), where + "." + key + "[" + std::to_string(i) + "]: expected a number");
    out.push_back(v[i].get<double>());
  }
  return out;
}

// Index of the cell [g[i], g[i+1]] holding x and the weight of g[i+1]; clamped outside the grid.
std::pair<size_t, double> Cell(const std::vector<double>& g, double x) {
  if (g.size() == 1 || x <= g.front()) return {0, 0.0};
  if (x >= g.back()) return {g.size() - 2, 1.0};
  size_t i = 0;
  while (i + 2 < g.size() && x > g[i + 1]) ++i;
  return {i, (x - g[i]) / (g[i + 1] - g[i])};
}

}  // namespace

void MouthPopulationTable::Check(const std::string& where) const {
  for (const auto* g : {&shape, &arrangement}) {
    const std::string name = g == &shape ? "shape" : "arrangement";
    Require(!g->empty(), where + "." + name + ": no intensities");
    for (size_t i = 0; i < g->size(); ++i) {
      Require(std::isfinite((*g)[i]) && (*g)[i] >= 0 && (*g)[i] <= 10,
              where + "." + name + "[" + std::to_string(i) + "]: intensity must be in [0, 10]");
      Require(i == 0 || (*g)[i] > (*g)[i - 1], where + "." + name + ": intensities must ascend");
    }
  }
  Require(entries.size() == shape.size() * arrangement.size(),
          where + ".entries: " + std::to_string(entries.size()) + " entries for a " +
              std::to_string(shape.size()) + " x " + std::to_string(arrangement.size()) + " grid");
  Require(training_size >= 2, where + ".training_size: expected at least 2 faces");
  for (size_t k = 0; k < entries.size(); ++k) {
    const MouthPopulation& p = entries[k];
    const std::string at = where + ".entries[" + std::to_string(k) + "]";
    Require(p.count >= 2 && p.count <= training_size, at + ".count: expected 2 .. training_size faces");
    for (double m : {p.width_mean, p.thickness_mean}) {
      Require(std::isfinite(m) && m > 0 && m < 100, at + ": a mean must be in (0, 100) inter-ocular distances");
    }
    for (double s : {p.width_std, p.thickness_std}) {
      Require(std::isfinite(s) && s > 0 && s < 100, at + ": a standard deviation must be in (0, 100)");
    }
  }
}

MouthPopulation PopulationAt(const MouthPopulationTable& table, double shape, double arrangement) {
  Require(std::isfinite(shape) && std::isfinite(arrangement), "mouth population: intensity not finite");
  Require(!table.entries.empty() && table.entries.size() == table.shape.size() * table.arrangement.size(),
          "mouth population: the table is empty or malformed");
  // Plain variables, not structured bindings: the lambda below captures them, which clang 14
  // (the fuzz build's compiler) does not allow for bindings.
  const auto shape_cell = Cell(table.shape, shape);
  const auto arrangement_cell = Cell(table.arrangement, arrangement);
  const size_t i = shape_cell.first, j = arrangement_cell.first;
  const double u = shape_cell.second, v = arrangement_cell.second;
  const size_t i1 = std::min(i + 1, table.shape.size() - 1), j1 = std::min(j + 1, table.arrangement.size() - 1);
  auto mix = [&](double MouthPopulation::*field) {
    return (1 - u) * (1 - v) * table.At(i, j).*field + (1 - u) * v * table.At(i, j1).*field +
           u * (1 - v) * table.At(i1, j).*field + u * v * table.At(i1, j1).*field;
  };
  MouthPopulation p;
  p.width_mean = mix(&MouthPopulation::width_mean);
  p.width_std = mix(&MouthPopulation::width_std);
  p.thickness_mean = mix(&MouthPopulation::thickness_mean);
  p.thickness_std = mix(&MouthPopulation::thickness_std);
  // The smallest count among the corners that carry weight (at a grid point, that entry's own:
  // Cell puts the last grid value at the upper end of the last cell, u or v = 1).
  p.count = std::numeric_limits<decltype(p.count)>::max();
  const double weights[4] = {(1 - u) * (1 - v), (1 - u) * v, u * (1 - v), u * v};
  const size_t rows[4] = {i, i, i1, i1}, cols[4] = {j, j1, j, j1};
  for (int c = 0; c < 4; ++c) {
    if (weights[c] > 0) p.count = std::min(p.count, table.At(rows[c], cols[c]).count);
  }
  const double s = std::clamp(shape, table.shape.front(), table.shape.back());
  const double a = std::clamp(arrangement, table.arrangement.front(), table.arrangement.back());
  const bool between = (u > 0 && u < 1) || (v > 0 && v < 1);
  p.provenance = table.provenance + ", as caricatures at shape " + Num(s) + ", arrangement " + Num(a) +
                 (s != shape || a != arrangement ? " (the grid's nearest)" : "") + (between ? " (interpolated)" : "");
  return p;
}

std::vector<landmarks::Shape> PopulationCaricatures(const std::vector<landmarks::Shape>& faces,
                                                    const caricature::Eigenspace& space,
                                                    const caricature::CaricatureOptions& options,
                                                    const ProgressFn& progress) {
  options.Check();
  std::vector<landmarks::Shape> caricatures;
  int64_t done = 0;
  for (const auto& face : faces) {
    try {
      const caricature::Caricature c = caricature::MakeCaricature(face, space, options);
      if (c.adjustment.ok()) caricatures.push_back(c.in_image);
    } catch (const Error&) {
      // A face the caricature cannot normalise is not spoken either.
    }
    ReportProgress(progress, ++done, static_cast<int64_t>(faces.size()));
  }
  return caricatures;
}

MouthPopulationTable BuildMouthPopulationTable(const std::vector<landmarks::Shape>& faces,
                                               const caricature::Eigenspace& space,
                                               const std::vector<double>& shape_grid,
                                               const std::vector<double>& arrangement_grid,
                                               const caricature::CaricatureOptions& base, std::string provenance,
                                               const ProgressFn& progress) {
  Require(faces.size() >= 2, "mouth population: need at least 2 faces");
  MouthPopulationTable t;
  t.shape = shape_grid;
  t.arrangement = arrangement_grid;
  t.training_size = static_cast<int>(faces.size());
  t.provenance = std::move(provenance);
  t.space = space.provenance;
  const auto total = static_cast<int64_t>(faces.size() * shape_grid.size() * arrangement_grid.size());
  int64_t done = 0;
  for (double s : shape_grid) {
    for (double a : arrangement_grid) {
      caricature::CaricatureOptions co = base;
      co.shape = s;
      co.arrangement = a;
      co.part_shape.clear();
      const int64_t before = done;
      const std::vector<landmarks::Shape> caricatures = PopulationCaricatures(
          faces, space, co, [&](int64_t k, int64_t) { ReportProgress(progress, done = before + k, total); });
      t.entries.push_back(MouthPopulationOf(caricatures, t.provenance));
    }
  }
  // Check the grid only now (MakeCaricature's Check has vetted each intensity's range first).
  t.Check("mouth population");
  return t;
}

nlohmann::json MouthPopulationTableToJson(const MouthPopulationTable& t, int digits) {
  Require(digits >= 0 && digits <= 17, "mouth population: significant digits must be in 0..17");
  nlohmann::ordered_json j;
  j["format"] = kFormat;
  j["format_version"] = t.format_version;
  j["provenance"] = t.provenance;
  j["space"] = t.space;
  j["training_size"] = t.training_size;
  j["shape"] = t.shape;
  j["arrangement"] = t.arrangement;
  nlohmann::ordered_json entries = nlohmann::ordered_json::array();
  for (size_t i = 0; i < t.shape.size(); ++i) {
    for (size_t k = 0; k < t.arrangement.size(); ++k) {
      const MouthPopulation& p = t.At(i, k);
      entries.push_back({{"shape", t.shape[i]},
                         {"arrangement", t.arrangement[k]},
                         {"count", p.count},
                         {"width_mean", Round(p.width_mean, digits)},
                         {"width_std", Round(p.width_std, digits)},
                         {"thickness_mean", Round(p.thickness_mean, digits)},
                         {"thickness_std", Round(p.thickness_std, digits)}});
    }
  }
  j["entries"] = entries;
  return nlohmann::json(j);
}

MouthPopulationTable MouthPopulationTableFromJson(const nlohmann::json& j, const std::string& where) {
  Require(j.is_object(), where + ": expected a JSON object");
  const auto& format = Member(j, "format", where);
  Require(format.is_string() && format.get<std::string>() == kFormat,
          where + ".format: expected '" + std::string(kFormat) + "'");
  const auto& version = Member(j, "format_version", where);
  Require(version.is_number_integer() && version.get<int64_t>() >= 1 &&
              version.get<int64_t>() <= kMouthPopulationFormatVersion,
          where + ".format_version: this expcap reads version 1 to " + std::to_string(kMouthPopulationFormatVersion));
  MouthPopulationTable t;
  t.format_version = version.get<int>();
  for (auto [key, field] : {std::pair{"provenance", &t.provenance}, std::pair{"space", &t.space}}) {
    if (const auto it = j.find(key); it != j.end()) {
      Require(it->is_string(), where + "." + key + ": expected a string");
      *field = it->get<std::string>();
    }
  }
  const auto& size = Member(j, "training_size", where);
  Require(size.is_number_integer() && size.get<int64_t>() >= 2 && size.get<int64_t>() < (1 << 30),
          where + ".training_size: expected an integer >= 2");
  t.training_size = size.get<int>();
  t.shape = Grid(j, "shape", where);
  t.arrangement = Grid(j, "arrangement", where);
  const auto& entries = Member(j, "entries", where);
  Require(entries.is_array() && entries.size() == t.shape.size() * t.arrangement.size(),
          where + ".entries: expected " + std::to_string(t.shape.size() * t.arrangement.size()) +
              " entries (shape x arrangement, row-major)");
  for (size_t k = 0; k < entries.size(); ++k) {
    const auto& e = entries[k];
    const std::string at = where + ".entries[" + std::to_string(k) + "]";
    Require(e.is_object(), at + ": expected an object");
    const size_t i = k / t.arrangement.size(), jj = k % t.arrangement.size();
    Require(Number(e, "shape", at) == t.shape[i] && Number(e, "arrangement", at) == t.arrangement[jj],
            at + ": intensities are not those of the grid at this place (row-major)");
    const auto& count = Member(e, "count", at);
    Require(count.is_number_integer() && count.get<int64_t>() >= 0 && count.get<int64_t>() < (1 << 30),
            at + ".count: expected a non-negative integer");
    MouthPopulation p;
    p.count = count.get<int>();
    p.width_mean = Number(e, "width_mean", at);
    p.width_std = Number(e, "width_std", at);
    p.thickness_mean = Number(e, "thickness_mean", at);
    p.thickness_std = Number(e, "thickness_std", at);
    p.provenance = t.provenance;
    t.entries.push_back(p);
  }
  t.Check(where);
  return t;
}

void SaveMouthPopulationTable(const MouthPopulationTable& t, const std::filesystem::path& path, int digits) {
  t.Check("mouth population");
  WriteFileAtomically(path, MouthPopulationTableToJson(t, digits).dump() + "\n");
}

MouthPopulationTable MouthPopulationTableFromText(const std::string& text, const std::string& where) {
  const nlohmann::json j = ParseJsonText(text, where);
  try {
    return MouthPopulationTableFromJson(j, where);
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": malformed mouth population (" + std::string(e.what()) + ")");
  }
}

MouthPopulationTable LoadMouthPopulationTable(const std::filesystem::path& path) {
  return MouthPopulationTableFromText(ReadFileText(path, "a mouth population file", "expcap eigenspace mouth-population"),
                                      path.string());
}

const MouthPopulationTable& DefaultMouthPopulationTable() {
  // Loaded once; a failure is not cached, so the next call reports it again.
  static std::mutex mutex;
  static std::unique_ptr<MouthPopulationTable> table;
  std::lock_guard<std::mutex> lock(mutex);
  if (!table) table = std::make_unique<MouthPopulationTable>(LoadMouthPopulationTable(FindDataFile(kDefaultFile)));
  return *table;
}

}  // namespace expcap::speech
