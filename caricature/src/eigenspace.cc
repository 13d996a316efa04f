#include "expcap/caricature/eigenspace.h"

#include <cmath>
#include <mutex>

#include "expcap/base/atomic_file.h"
#include "expcap/base/data_path.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "expcap/caricature/face_model.h"
#include "expcap/normalize/canonical.h"

namespace expcap::caricature {
namespace {

namespace lm = expcap::landmarks;

constexpr const char* kFormat = "expcap-eigenspace";
constexpr const char* kFrame = "canonical-triangle";
constexpr const char* kPartShape = "relative to the part centre, size not normalised";

const nlohmann::json& Member(const nlohmann::json& j, const std::string& key,
                             const std::string& where) {
  if (!j.is_object()) throw Error(where + ": expected an object");
  auto it = j.find(key);
  if (it == j.end()) throw Error(where + "." + key + ": missing");
  return *it;
}

std::string StringMember(const nlohmann::json& j, const std::string& key, const std::string& where) {
  const auto& v = Member(j, key, where);
  if (!v.is_string()) throw Error(where + "." + key + ": expected a string");
  return v.get<std::string>();
}

double Round(double v, int digits) {
  if (digits <= 0 || !std::isfinite(v) || v == 0.0) return v;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return std::strtod(buf, nullptr);
}

Eigen::VectorXd PartVector(const lm::Shape& face, lm::Part part) {
  return lm::Flatten(PartShape(face, part));
}

}  // namespace

void EigenspaceOptions::Check() const {
  Require(max_components >= 1 && max_components <= 100,
          "eigenspace max_components must be in 1..100");
  Require(std::isfinite(max_explained_fraction) && max_explained_fraction > 0.0 &&
              max_explained_fraction <= 1.0,
          "eigenspace max_explained_fraction must be in (0, 1]");
}

const lm::Pca& Eigenspace::part(lm::Part p) const {
  auto it = parts.find(p);
  if (it == parts.end()) throw Error("eigenspace has no part '" + std::string(lm::PartName(p)) + "'");
  return it->second;
}

Eigenspace BuildEigenspace(const std::vector<lm::Shape>& faces, const EigenspaceOptions& options,
                           std::string provenance, const ProgressFn& progress) {
  options.Check();
  Require(faces.size() >= 3, "an eigenspace needs at least 3 faces, got " +
                                 std::to_string(faces.size()));
  const auto n = static_cast<Eigen::Index>(faces.size());
  std::vector<lm::Shape> canonical;
  canonical.reserve(faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    Require(faces[f].AllFinite(), "eigenspace: face " + std::to_string(f) + " has a non-finite point");
    try {
      canonical.push_back(lm::Apply(normalize::TriangleCanonicalFromImage(faces[f]), faces[f]));
    } catch (const Error& e) {
      throw Error("eigenspace: face " + std::to_string(f) + ": " + e.what());
    }
    ReportProgress(progress, static_cast<int64_t>(f + 1), static_cast<int64_t>(faces.size()));
  }
  lm::PcaOptions pca;
  pca.max_components = options.max_components;
  pca.max_explained_fraction = options.max_explained_fraction;
  Eigenspace space;
  for (lm::Part part : kParts) {
    const auto dims = 2 * static_cast<Eigen::Index>(lm::PartPoints(part).size());
    Eigen::MatrixXd rows(n, dims);
    for (Eigen::Index f = 0; f < n; ++f) rows.row(f) = PartVector(canonical[f], part).transpose();
    space.parts.emplace(part, lm::Pca::Fit(rows, pca));
  }
  Eigen::MatrixXd rows(n, 2 * lm::kNumArrangementPoints);
  for (Eigen::Index f = 0; f < n; ++f) {
    rows.row(f) = lm::Flatten(ArrangementMatrix(canonical[f])).transpose();
  }
  space.arrangement = lm::Pca::Fit(rows, pca);
  lm::Shape mean = lm::Shape::Zero();
  for (const auto& c : canonical) mean = mean + c;
  space.mean_face = mean * (1.0 / static_cast<double>(n));
  space.training_size = static_cast<int>(n);
  space.provenance = std::move(provenance);
  return space;
}

nlohmann::json EigenspaceToJson(const Eigenspace& space, int digits) {
  Require(digits >= 0 && digits <= 17, "eigenspace: significant digits must be in 0..17");
  nlohmann::json j;
  j["format"] = kFormat;
  j["version"] = kEigenspaceFormatVersion;
  j["scheme"] = std::string(lm::kSchemeName);
  j["frame"] = kFrame;
  j["canonical_triangle_area"] = normalize::kCanonicalTriangleArea;
  j["part_shape"] = kPartShape;
  j["training_size"] = space.training_size;
  j["provenance"] = space.provenance;
  nlohmann::json mean = nlohmann::json::array();
  for (int i = 0; i < lm::kNumPoints; ++i) {
    mean.push_back({Round(space.mean_face[i].x(), digits), Round(space.mean_face[i].y(), digits)});
  }
  j["mean_face"] = std::move(mean);
  nlohmann::json parts = nlohmann::json::object();
  for (lm::Part part : kParts) {
    nlohmann::json p;
    p["points"] = std::vector<int>(lm::PartPoints(part).begin(), lm::PartPoints(part).end());
    p["pca"] = space.part(part).ToJson(digits);
    parts[std::string(lm::PartName(part))] = std::move(p);
  }
  j["parts"] = std::move(parts);
  nlohmann::json arr;
  nlohmann::json names = nlohmann::json::array();
  for (int k = 0; k < lm::kNumArrangementPoints; ++k) {
    names.push_back(std::string(lm::ArrangementName(static_cast<lm::ArrangementPoint>(k))));
  }
  arr["points"] = std::move(names);
  arr["pca"] = space.arrangement.ToJson(digits);
  j["arrangement"] = std::move(arr);
  return j;
}

Eigenspace EigenspaceFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw Error(where + ": not an eigenspace file (expected a JSON object)");
  const auto& format = Member(j, "format", where);
  Require(format.is_string() && format.get<std::string>() == kFormat,
          where + ": not an expcap eigenspace file (format is " + format.dump() + ", expected \"" +
              kFormat + "\")");
  const auto& version = Member(j, "version", where);
  Require(version.is_number_integer(), where + ".version: expected an integer");
  const int v = version.get<int>();
  Require(v >= 1 && v <= kEigenspaceFormatVersion,
          where + ": eigenspace version " + std::to_string(v) +
              " is not supported (this expcap reads up to " +
              std::to_string(kEigenspaceFormatVersion) + ")");
  Require(StringMember(j, "scheme", where) == lm::kSchemeName,
          where + ".scheme: '" + StringMember(j, "scheme", where) + "', expected '" +
              std::string(lm::kSchemeName) + "'");
  Require(StringMember(j, "frame", where) == kFrame,
          where + ".frame: '" + StringMember(j, "frame", where) + "', expected '" + kFrame + "'");
  const auto& area = Member(j, "canonical_triangle_area", where);
  Require(area.is_number() && area.get<double>() == normalize::kCanonicalTriangleArea,
          where + ".canonical_triangle_area: expected " +
              std::to_string(normalize::kCanonicalTriangleArea));
  Eigenspace space;
  space.format_version = v;
  const auto& ts = Member(j, "training_size", where);
  Require(ts.is_number_integer() && ts.get<int64_t>() >= 2 && ts.get<int64_t>() < (1 << 30),
          where + ".training_size: expected an integer >= 2");
  space.training_size = ts.get<int>();
  if (auto it = j.find("provenance"); it != j.end()) {
    Require(it->is_string(), where + ".provenance: expected a string");
    space.provenance = it->get<std::string>();
  }
  const auto& mean = Member(j, "mean_face", where);
  Require(mean.is_array() && mean.size() == lm::kNumPoints,
          where + ".mean_face: expected " + std::to_string(lm::kNumPoints) + " points");
  for (int i = 0; i < lm::kNumPoints; ++i) {
    const auto& p = mean[static_cast<size_t>(i)];
    const std::string at = where + ".mean_face[" + std::to_string(i) + "]";
    Require(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number(),
            at + ": expected [x, y]");
    space.mean_face[i] = {p[0].get<double>(), p[1].get<double>()};
    Require(space.mean_face[i].allFinite(), at + ": not finite");
  }
  const auto& parts = Member(j, "parts", where);
  Require(parts.is_object(), where + ".parts: expected an object");
  for (const auto& [name, value] : parts.items()) {
    Require(lm::PartFromName(name).has_value(), where + ".parts: unknown part '" + name + "'");
    (void)value;
  }
  for (lm::Part part : kParts) {
    const std::string name(lm::PartName(part));
    const std::string at = where + ".parts." + name;
    const auto& p = Member(parts, name, where + ".parts");
    const auto& points = Member(p, "points", at);
    const auto expected = lm::PartPoints(part);
    bool same = points.is_array() && points.size() == expected.size();
    for (size_t i = 0; same && i < expected.size(); ++i) {
      same = points[i].is_number_integer() && points[i].get<int>() == expected[i];
    }
    Require(same, at + ".points: not the " + name + " points of the " +
                      std::string(lm::kSchemeName) + " scheme");
    lm::Pca pca = lm::Pca::FromJson(Member(p, "pca", at), at + ".pca");
    Require(pca.dims() == 2 * static_cast<int>(expected.size()),
            at + ".pca: dimension " + std::to_string(pca.dims()) + ", expected " +
                std::to_string(2 * expected.size()));
    space.parts.emplace(part, std::move(pca));
  }
  const auto& arr = Member(j, "arrangement", where);
  const auto& names = Member(arr, "points", where + ".arrangement");
  bool same = names.is_array() && names.size() == lm::kNumArrangementPoints;
  for (int k = 0; same && k < lm::kNumArrangementPoints; ++k) {
    same = names[static_cast<size_t>(k)].is_string() &&
           names[static_cast<size_t>(k)].get<std::string>() ==
               lm::ArrangementName(static_cast<lm::ArrangementPoint>(k));
  }
  Require(same, where + ".arrangement.points: not the six arrangement points of paper 3.2");
  space.arrangement = lm::Pca::FromJson(Member(arr, "pca", where + ".arrangement"),
                                        where + ".arrangement.pca");
  Require(space.arrangement.dims() == 2 * lm::kNumArrangementPoints,
          where + ".arrangement.pca: dimension " + std::to_string(space.arrangement.dims()) +
              ", expected 12");
  return space;
}

void SaveEigenspace(const Eigenspace& space, const std::filesystem::path& path, int digits) {
  WriteFileAtomically(path, EigenspaceToJson(space, digits).dump() + "\n");
}

Eigenspace LoadEigenspace(const std::filesystem::path& path) {
  const std::string text = ReadFileText(path, "an eigenspace file", "expcap eigenspace build writes one");
  return EigenspaceFromJson(ParseJsonText(text, path.string()), path.string());
}

const Eigenspace& DefaultEigenspace() {
  // Loaded once; a failure is not cached, so the next call reports it again.
  static std::mutex mutex;
  static std::unique_ptr<Eigenspace> space;
  std::lock_guard<std::mutex> lock(mutex);
  if (!space) space = std::make_unique<Eigenspace>(LoadEigenspace(FindDataFile(kDefaultEigenspaceFile)));
  return *space;
}

FaceCoefficients ProjectFace(const Eigenspace& space, const lm::Shape& face) {
  Require(face.AllFinite(), "eigenspace projection: the face has a non-finite point");
  FaceCoefficients out;
  for (lm::Part part : kParts) out.parts[part] = space.part(part).Project(PartVector(face, part));
  out.arrangement = space.arrangement.Project(lm::Flatten(ArrangementMatrix(face)));
  return out;
}

}  // namespace expcap::caricature
