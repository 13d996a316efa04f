// Robustness of the eigenspace caricature over a population of real annotated faces (issue 8,
// "What must be shown"): at each intensity, how many faces the merge leaves broken before the
// constraint adjustment and after it, against the classic uniform exaggeration away from the mean
// face (similarity-aligned, all points); how far the adjustment moved points; pictures of the
// worst cases; and the variance explained per space. Run through scripts/eval_caricature.sh.
//
// Usage: caricature_eval FACES_DIR OUT_DIR [--space SPACE.json]
//   FACES_DIR: .pts files; without --space the eigenspace is built from the same faces.
//   OUT_DIR gets summary.json, summary.md and worst_<k>x.png.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/constraints.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/caricature/face_model.h"
#include "expcap/landmarks/formats.h"
#include "expcap/viz/face_drawing.h"

namespace fs = std::filesystem;
namespace lm = expcap::landmarks;
namespace car = expcap::caricature;

namespace {

struct Row {
  double intensity = 0;
  int faces = 0;
  int uniform_broken = 0;
  int merged_broken = 0;      // eigenspace caricature before the adjustment
  int adjusted_broken = 0;    // after
  double mean_adjust_iod = 0;  // mean over adjusted faces of the largest displacement
  double max_adjust_iod = 0;
  double mean_move_iod = 0;    // mean point displacement caricature - input, IOD
  double uniform_mean_move_iod = 0;
  std::vector<int> worst;      // face indices by decreasing adjustment
  int backed_off = 0;          // faces drawn at a reduced intensity (intensity_scale < 1)
  double mean_ms = 0, max_ms = 0;  // MakeCaricature wall time per face (merge + adjust + back-off)
  std::string slowest;
};

double MeanMoveIod(const lm::Shape& a, const lm::Shape& b) {
  double s = 0;
  for (int i = 0; i < lm::kNumPoints; ++i) s += (a[i] - b[i]).norm();
  return s / lm::kNumPoints / b.InterOcularDistance();
}

std::string Fmt(double v, int prec = 3) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 3) {
      std::fprintf(stderr, "usage: caricature_eval FACES_DIR OUT_DIR [--space SPACE.json]\n");
      return 2;
    }
    const fs::path faces_dir = argv[1], out_dir = argv[2];
    std::string space_path;
    for (int a = 3; a + 1 < argc; ++a) {
      if (std::string(argv[a]) == "--space") space_path = argv[a + 1];
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(faces_dir)) {
      if (e.path().extension() == ".pts") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    expcap::Require(files.size() >= 3, faces_dir.string() + ": fewer than 3 .pts files");
    std::vector<lm::Shape> faces;
    for (const auto& f : files) faces.push_back(lm::ReadPts(f));
    fs::create_directories(out_dir);
    const car::Eigenspace space =
        space_path.empty() ? car::BuildEigenspace(faces) : car::LoadEigenspace(space_path);

    int annotations_broken = 0;
    for (const auto& f : faces) annotations_broken += car::CheckConstraints(f).empty() ? 0 : 1;

    nlohmann::ordered_json summary;
    summary["faces"] = faces.size();
    summary["space"] = space_path.empty() ? "built from the same faces" : space_path;
    summary["annotations_broken"] = annotations_broken;
    nlohmann::ordered_json variance = nlohmann::ordered_json::object();
    for (lm::Part p : car::kParts) {
      const auto& pca = space.part(p);
      variance[std::string(lm::PartName(p))] = {{"components", pca.num_components()},
                                               {"explained", pca.ExplainedFractions().sum()},
                                               {"first", pca.ExplainedFractions()[0]}};
    }
    variance["arrangement"] = {{"components", space.arrangement.num_components()},
                               {"explained", space.arrangement.ExplainedFractions().sum()},
                               {"first", space.arrangement.ExplainedFractions()[0]}};
    summary["variance"] = variance;

    std::vector<Row> rows;
    // The intensities of the issue (1x, 2x, 3x, shape and arrangement alike) and the defaults.
    struct Setting { std::string name; double shape, arrangement; };
    const car::CaricatureOptions defaults;
    const std::vector<Setting> settings = {{"1x", 1, 1}, {"2x", 2, 2}, {"3x", 3, 3},
                                           {"default", defaults.shape, defaults.arrangement}};
    nlohmann::ordered_json table = nlohmann::ordered_json::array();
    std::string md = "| setting | uniform baseline broken | eigenspace merge broken (before adjustment) | after adjustment | backed off | adjusted faces: mean / max largest displacement (IOD) | mean point move from input (IOD): eigenspace / uniform | ms per face: mean / max |\n| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const Setting& s : settings) {
      car::CaricatureOptions options;
      options.shape = s.shape;
      options.arrangement = s.arrangement;
      Row row;
      row.faces = static_cast<int>(faces.size());
      std::vector<std::pair<double, int>> by_adjust;
      int adjusted = 0;
      // The uniform baseline at the same intensity as the shapes (for "default": the shape one).
      for (size_t i = 0; i < faces.size(); ++i) {
        const lm::Shape u = car::UniformExaggeration(faces[i], space, s.shape);
        row.uniform_broken += car::CheckConstraints(u).empty() ? 0 : 1;
        row.uniform_mean_move_iod += MeanMoveIod(u, faces[i]);
        const auto t0 = std::chrono::steady_clock::now();
        const car::Caricature c = car::MakeCaricature(faces[i], space, options);
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        row.mean_ms += ms;
        if (ms > row.max_ms) {
          row.max_ms = ms;
          row.slowest = files[i].filename().string();
        }
        row.backed_off += c.intensity_scale < 1.0 ? 1 : 0;
        row.merged_broken += c.adjustment.before.empty() ? 0 : 1;
        row.adjusted_broken += c.adjustment.ok() ? 0 : 1;
        if (!c.adjustment.before.empty()) {
          ++adjusted;
          row.mean_adjust_iod += c.adjustment.max_displacement_iod;
          row.max_adjust_iod = std::max(row.max_adjust_iod, c.adjustment.max_displacement_iod);
        }
        row.mean_move_iod += MeanMoveIod(c.in_image, faces[i]);
        by_adjust.push_back({c.adjustment.ok() ? c.adjustment.max_displacement_iod : 1e9, static_cast<int>(i)});
      }
      row.mean_ms /= static_cast<double>(faces.size());
      row.mean_adjust_iod = adjusted ? row.mean_adjust_iod / adjusted : 0.0;
      row.mean_move_iod /= static_cast<double>(faces.size());
      row.uniform_mean_move_iod /= static_cast<double>(faces.size());
      std::sort(by_adjust.rbegin(), by_adjust.rend());
      for (int w = 0; w < 4 && w < static_cast<int>(by_adjust.size()); ++w) row.worst.push_back(by_adjust[static_cast<size_t>(w)].second);
      nlohmann::ordered_json j;
      j["setting"] = s.name;
      j["shape"] = s.shape;
      j["arrangement"] = s.arrangement;
      j["uniform_broken"] = row.uniform_broken;
      j["merged_broken"] = row.merged_broken;
      j["adjusted_broken"] = row.adjusted_broken;
      j["mean_adjust_iod"] = row.mean_adjust_iod;
      j["max_adjust_iod"] = row.max_adjust_iod;
      j["backed_off"] = row.backed_off;
      j["mean_ms"] = row.mean_ms;
      j["max_ms"] = row.max_ms;
      j["slowest"] = row.slowest;
      j["mean_move_iod"] = row.mean_move_iod;
      j["uniform_mean_move_iod"] = row.uniform_mean_move_iod;
      nlohmann::ordered_json worst = nlohmann::ordered_json::array();
      for (int w : row.worst) worst.push_back(files[static_cast<size_t>(w)].filename().string());
      j["worst"] = worst;
      table.push_back(j);
      md += "| " + s.name + " (shape " + Fmt(s.shape, 1) + ", arrangement " + Fmt(s.arrangement, 1) + ") | " +
            std::to_string(row.uniform_broken) + " / " + std::to_string(row.faces) + " | " +
            std::to_string(row.merged_broken) + " | " + std::to_string(row.adjusted_broken) + " | " + std::to_string(row.backed_off) + " | " +
            Fmt(row.mean_adjust_iod) + " / " + Fmt(row.max_adjust_iod) + " | " + Fmt(row.mean_move_iod) +
            " / " + Fmt(row.uniform_mean_move_iod) + " | " + Fmt(row.mean_ms, 1) + " / " + Fmt(row.max_ms, 0) + " |\n";

      // Worst cases: input, uniform, merged (before adjustment), caricature.
      std::vector<cv::Mat> frames;
      std::vector<std::string> labels;
      expcap::viz::FaceDrawingOptions drawing;
      drawing.width_px = 256;
      drawing.height_px = 256;
      for (int w : row.worst) {
        const lm::Shape& f = faces[static_cast<size_t>(w)];
        const car::Caricature c = car::MakeCaricature(f, space, options);
        const std::string name = files[static_cast<size_t>(w)].stem().string();
        frames.push_back(expcap::viz::RenderFaceDrawing(f, drawing));
        labels.push_back(name + " input");
        frames.push_back(expcap::viz::RenderFaceDrawing(car::UniformExaggeration(f, space, s.shape), drawing));
        labels.push_back("uniform " + Fmt(s.shape, 1) + "x");
        frames.push_back(expcap::viz::RenderFaceDrawing(c.merged_in_canonical, drawing));
        labels.push_back("merged, " + std::to_string(c.adjustment.before.size()) + " violations");
        frames.push_back(expcap::viz::RenderFaceDrawing(c.in_canonical, drawing));
        labels.push_back("adjusted, max " + Fmt(c.adjustment.max_displacement_iod, 2) + " IOD");
      }
      expcap::viz::ContactSheetOptions sheet;
      sheet.columns = 4;
      sheet.cell_width_px = 220;
      sheet.title = "worst at " + s.name + ": input, uniform, merge, adjusted";
      expcap::viz::WriteContactSheet(frames, labels, out_dir / ("worst_" + s.name + ".png"), sheet);
      std::fprintf(stderr, "%s: uniform broken %d, merged broken %d, after adjustment %d, backed off %d, %.1f ms mean, %.0f max (%s)\n",
                   s.name.c_str(), row.uniform_broken, row.merged_broken, row.adjusted_broken, row.backed_off,
                   row.mean_ms, row.max_ms, row.slowest.c_str());
    }
    summary["settings"] = table;
    expcap::WriteFileAtomically(out_dir / "summary.json", summary.dump(2) + "\n");
    std::string vmd = "\n| space | components | variance explained | first component |\n| --- | --- | --- | --- |\n";
    for (const auto& [name, v] : variance.items()) {
      vmd += "| " + name + " | " + std::to_string(v["components"].get<int>()) + " | " +
             Fmt(100.0 * v["explained"].get<double>(), 2) + " % | " + Fmt(100.0 * v["first"].get<double>(), 1) + " % |\n";
    }
    expcap::WriteFileAtomically(out_dir / "summary.md",
                                std::to_string(faces.size()) + " faces; the annotations themselves: " +
                                    std::to_string(annotations_broken) + " broken.\n\n" + md + vmd);
    std::fputs((md + vmd).c_str(), stdout);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "caricature_eval: error: %s\n", e.what());
    return 1;
  }
}
