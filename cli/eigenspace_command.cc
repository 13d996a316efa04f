// expcap eigenspace build FACES... -o SPACE.json: the eigenspaces of the part shapes and of the
// part arrangement (caricature/eigenspace.h, paper 3.1-3.2) of a population of faces.
// expcap eigenspace show SPACE.json [--json] [--picture OUT.png]: variance per component and
// space, and a picture of the mean face and of +-2 sigma along the first components.
// expcap eigenspace mouth-population FACES... [--space SPACE.json] -o OUT.json: the mouth population
// of speech (paper 5.1 (1)) at a grid of caricature intensities: the faces made caricatures by that
// eigenspace and their mouths measured (speech/population.h; models/mouth_population.json).
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/caricature/face_model.h"
#include "expcap/speech/population.h"
#include "expcap/viz/face_drawing.h"
#include "face_inputs.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

namespace lm = expcap::landmarks;
namespace car = expcap::caricature;

struct BuildArgs {
  std::vector<std::string> inputs;
  std::string output;
  int64_t frame = -1;
  int max_components = 15;
  int digits = 8;
  std::string provenance;
  bool json = false;
};

struct MouthArgs {
  std::vector<std::string> inputs;
  std::string output, space, provenance;
  int64_t frame = -1;
  std::vector<double> shape_grid{1, 1.5, 2, 2.5, 3};
  std::vector<double> arrangement_grid{1, 1.5, 2, 2.5, 3};
  int digits = 6;
};

struct ShowArgs {
  std::string space;
  bool json = false;
  std::string picture;
  int components = 3;
  double sigmas = 2.0;
};

void RunBuild(const BuildArgs& args, const GlobalFlags& flags) {
  RequireExtension(args.output, {".json"}, "-o", "a .json file");
  RequireOutputFolder(args.output, "-o");
  for (const auto& in : args.inputs) RequireNotAnInput(args.output, in, "-o", "input");
  Require(args.digits == 0 || (args.digits >= 4 && args.digits <= 17),
          "--digits must be 0 (exact) or in 4..17");
  car::EigenspaceOptions options;
  options.max_components = args.max_components;
  options.Check();
  FaceInputOptions in_options;
  if (args.frame >= 0) in_options.frame = args.frame;
  ProgressBar bar("reading faces", flags.quiet);
  const FaceInputs faces = ReadFaceInputs(args.inputs, in_options, bar.AsCallback());
  bar.Finish();
  std::vector<lm::Shape> shapes;
  for (const auto& f : faces.faces) shapes.push_back(f.shape_in_image);
  const std::string provenance =
      args.provenance.empty() ? std::to_string(shapes.size()) + " faces given to expcap eigenspace build"
                              : args.provenance;
  const car::Eigenspace space = car::BuildEigenspace(shapes, options, provenance);
  car::SaveEigenspace(space, args.output, args.digits);
  if (args.json) {
    nlohmann::ordered_json j;
    j["output"] = args.output;
    j["faces"] = shapes.size();
    j["skipped"] = faces.skipped;
    PrintJson(j);
  } else if (!flags.quiet) {
    std::fprintf(stderr, "eigenspace: %zu faces (%d skipped) -> %s\n", shapes.size(), faces.skipped,
                 args.output.c_str());
  }
}

void RunMouthPopulation(const MouthArgs& args, const GlobalFlags& flags) {
  RequireExtension(args.output, {".json"}, "-o", "a .json file");
  RequireOutputFolder(args.output, "-o");
  for (const auto& in : args.inputs) RequireNotAnInput(args.output, in, "-o", "input");
  if (!args.space.empty()) RequireNotAnInput(args.output, args.space, "-o", "eigenspace (--space)");
  Require(args.digits == 0 || (args.digits >= 4 && args.digits <= 17), "--digits must be 0 (exact) or in 4..17");
  for (const auto* g : {&args.shape_grid, &args.arrangement_grid}) {
    const char* name = g == &args.shape_grid ? "--shape-grid" : "--arrangement-grid";
    Require(!g->empty() && g->size() <= 64, std::string(name) + ": give 1 to 64 intensities");
    for (size_t i = 0; i < g->size(); ++i) {
      Require(std::isfinite((*g)[i]) && (*g)[i] >= 0 && (*g)[i] <= 10, std::string(name) + ": intensities must be in [0, 10]");
      Require(i == 0 || (*g)[i] > (*g)[i - 1], std::string(name) + ": intensities must ascend");
    }
  }
  car::Eigenspace loaded;
  if (!args.space.empty()) loaded = car::LoadEigenspace(args.space);
  const car::Eigenspace& space = args.space.empty() ? car::DefaultEigenspace() : loaded;
  FaceInputOptions in_options;
  if (args.frame >= 0) in_options.frame = args.frame;
  std::vector<lm::Shape> shapes;
  {
    ProgressBar bar("reading faces", flags.quiet);
    const FaceInputs faces = ReadFaceInputs(args.inputs, in_options, bar.AsCallback());
    for (const auto& f : faces.faces) shapes.push_back(f.shape_in_image);
  }
  const std::string provenance =
      args.provenance.empty() ? std::to_string(shapes.size()) + " faces given to expcap eigenspace mouth-population"
                              : args.provenance;
  speech::MouthPopulationTable table;
  {
    ProgressBar bar("caricatures", flags.quiet);
    table = speech::BuildMouthPopulationTable(shapes, space, args.shape_grid, args.arrangement_grid, {}, provenance,
                                              bar.AsCallback());
  }
  speech::SaveMouthPopulationTable(table, args.output, args.digits);
  if (!flags.quiet) {
    for (size_t i = 0; i < table.shape.size(); ++i) {
      for (size_t j = 0; j < table.arrangement.size(); ++j) {
        const speech::MouthPopulation& p = table.At(i, j);
        std::fprintf(stderr, "shape %g arrangement %g: %d mouths, width/IOD %.4f +- %.4f, thickness/IOD %.4f +- %.4f\n",
                     table.shape[i], table.arrangement[j], p.count, p.width_mean, p.width_std, p.thickness_mean,
                     p.thickness_std);
      }
    }
    std::fprintf(stderr, "mouth population: %zu faces, %zu x %zu intensities -> %s\n", shapes.size(),
                 table.shape.size(), table.arrangement.size(), args.output.c_str());
  }
}

struct SpaceRow {
  std::string name;
  const lm::Pca* pca;
  std::optional<lm::Part> part;
};

std::vector<SpaceRow> Spaces(const car::Eigenspace& space) {
  std::vector<SpaceRow> rows;
  for (lm::Part part : car::kParts) {
    rows.push_back({std::string(lm::PartName(part)), &space.part(part), part});
  }
  rows.push_back({"arrangement", &space.arrangement, std::nullopt});
  return rows;
}

void WritePicture(const car::Eigenspace& space, const ShowArgs& args) {
  // One row per space: -s sigma, mean, +s sigma for each of the first components.
  std::vector<cv::Mat> frames;
  std::vector<std::string> labels;
  viz::FaceDrawingOptions drawing;
  drawing.width_px = 240;
  drawing.height_px = 260;
  // One page transform for every cell, fitted on the mean face with room for the +-2 sigma faces.
  drawing.margin = 0.14;
  const lm::Affine2d page = viz::FitPageFromShape(space.mean_face, drawing);
  viz::FaceDrawingExtras extras;
  extras.page_from_shape = page;
  const int columns = 1 + 2 * args.components;
  for (const SpaceRow& row : Spaces(space)) {
    frames.push_back(viz::RenderFaceDrawing(space.mean_face, drawing, extras));
    labels.push_back(row.name + ": mean");
    for (int c = 0; c < args.components; ++c) {
      for (double s : {-args.sigmas, args.sigmas}) {
        if (c < row.pca->num_components()) {
          frames.push_back(viz::RenderFaceDrawing(car::ComponentFace(space, row.part, c, s), drawing, extras));
          char label[64];
          std::snprintf(label, sizeof label, "%d: %+g sd (%.0f%%)", c + 1, s,
                        100.0 * row.pca->ExplainedFractions()[c]);
          labels.push_back(label);
        } else {
          frames.push_back(cv::Mat(drawing.height_px, drawing.width_px, CV_8UC3, cv::Scalar(255, 255, 255)));
          labels.push_back("");
        }
      }
    }
  }
  viz::ContactSheetOptions sheet;
  sheet.columns = columns;
  sheet.cell_width_px = 160;
  // Short enough for the narrowest sheet (--components 1: three cells).
  sheet.title = "mean, +-" + FormatNumber(args.sigmas) + " sd (" +
                std::to_string(space.training_size) + " faces)";
  viz::WriteContactSheet(frames, labels, args.picture, sheet);
}

void RunShow(const ShowArgs& args, const GlobalFlags& flags) {
  if (!args.picture.empty()) {
    RequireExtension(args.picture, {".png", ".svg", ".pdf"}, "--picture", "a .png, .svg or .pdf file");
    RequireOutputFolder(args.picture, "--picture");
    RequireNotAnInput(args.picture, args.space, "--picture", "eigenspace");
  }
  Require(args.components >= 1 && args.components <= 15, "--components must be in 1..15");
  Require(std::isfinite(args.sigmas) && args.sigmas > 0 && args.sigmas <= 5, "--sigmas must be in (0, 5]");
  const car::Eigenspace space = car::LoadEigenspace(args.space);
  if (args.json) {
    nlohmann::ordered_json j;
    j["file"] = args.space;
    j["format_version"] = space.format_version;
    j["training_size"] = space.training_size;
    j["provenance"] = space.provenance;
    nlohmann::ordered_json spaces = nlohmann::ordered_json::object();
    for (const SpaceRow& row : Spaces(space)) {
      nlohmann::ordered_json s;
      s["dims"] = row.pca->dims();
      s["components"] = row.pca->num_components();
      s["total_variance"] = row.pca->total_variance();
      s["explained"] = row.pca->ExplainedFractions().sum();
      nlohmann::ordered_json v = nlohmann::ordered_json::array(), f = nlohmann::ordered_json::array();
      for (int c = 0; c < row.pca->num_components(); ++c) {
        v.push_back(row.pca->variances()[c]);
        f.push_back(row.pca->ExplainedFractions()[c]);
      }
      s["variances"] = v;
      s["explained_per_component"] = f;
      spaces[row.name] = s;
    }
    j["spaces"] = spaces;
    PrintJson(j);
  } else {
    std::printf("eigenspace %s: %d training faces, format version %d\n", args.space.c_str(),
                space.training_size, space.format_version);
    if (!space.provenance.empty()) std::printf("provenance: %s\n", space.provenance.c_str());
    std::printf("variance in canonical units^2 (1 unit ~ 1 inter-ocular distance); %% of the space's total\n");
    std::printf("%-12s %4s %4s %10s %8s  %s\n", "space", "dims", "m", "variance", "kept", "per component (%)");
    for (const SpaceRow& row : Spaces(space)) {
      std::string per;
      for (int c = 0; c < row.pca->num_components(); ++c) {
        char b[16];
        std::snprintf(b, sizeof b, "%s%.1f", c ? " " : "", 100.0 * row.pca->ExplainedFractions()[c]);
        per += b;
      }
      std::printf("%-12s %4d %4d %10.3g %7.2f%%  %s\n", row.name.c_str(), row.pca->dims(),
                  row.pca->num_components(), row.pca->total_variance(),
                  100.0 * row.pca->ExplainedFractions().sum(), per.c_str());
    }
  }
  if (!args.picture.empty()) {
    WritePicture(space, args);
    if (!flags.quiet) std::fprintf(stderr, "eigenspace: picture -> %s\n", args.picture.c_str());
  }
}

}  // namespace

void RegisterEigenspace(CLI::App& app, const GlobalFlags& flags) {
  CLI::App* group = app.add_subcommand(
      "eigenspace", "Eigenspaces of part shapes and arrangement for caricatures (paper 3.1-3.2)");
  group->require_subcommand(1);

  auto build_args = std::make_shared<BuildArgs>();
  CLI::App* build = group->add_subcommand("build", "Build an eigenspace from a population of faces");
  build->add_option("FACES", build_args->inputs,
                    "Faces: .pts, landmarks CSV, track CSV/JSON (with --frame), images, folders")
      ->required();
  build->add_option("-o,--output", build_args->output, "Output eigenspace (.json)")->required();
  build->add_option("--frame", build_args->frame,
                    "Frame index to take from track files (default: the first successful one)");
  build->add_option("--max-components", build_args->max_components,
                    "Eigenvectors per space, m (paper: 15; bounded by each space's dimension)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  build->add_option("--digits", build_args->digits, "Significant digits in the file (0: exact)")
      ->capture_default_str();
  build->add_option("--provenance", build_args->provenance, "Where the faces came from (kept in the file)");
  build->add_flag("--json", build_args->json, "Print a summary as JSON on stdout");
  build->callback([build_args, &flags] { RunBuild(*build_args, flags); });

  auto mouth_args = std::make_shared<MouthArgs>();
  CLI::App* mouths = group->add_subcommand(
      "mouth-population", "Mouth width and lip thickness of faces made caricatures, on a grid of intensities (speak)");
  mouths->add_option("FACES", mouth_args->inputs,
                     "Faces: .pts, landmarks CSV, track CSV/JSON (with --frame), images, folders")
      ->required();
  mouths->add_option("-o,--output", mouth_args->output, "Output mouth population (.json)")->required();
  mouths->add_option("--space", mouth_args->space, "Eigenspace that makes the caricatures (default: the shipped one)");
  mouths->add_option("--frame", mouth_args->frame, "Frame index to take from track files");
  mouths->add_option("--shape-grid", mouth_args->shape_grid, "Shape intensities, ascending")
      ->delimiter(',')->capture_default_str();
  mouths->add_option("--arrangement-grid", mouth_args->arrangement_grid, "Arrangement intensities, ascending")
      ->delimiter(',')->capture_default_str();
  mouths->add_option("--digits", mouth_args->digits, "Significant digits in the file (0: exact)")->capture_default_str();
  mouths->add_option("--provenance", mouth_args->provenance, "Where the faces came from (kept in the file)");
  mouths->callback([mouth_args, &flags] { RunMouthPopulation(*mouth_args, flags); });

  auto show_args = std::make_shared<ShowArgs>();
  CLI::App* show = group->add_subcommand("show", "Variance per component and space; a picture of the components");
  show->add_option("SPACE", show_args->space, "Eigenspace file (.json)")->required();
  show->add_flag("--json", show_args->json, "Print as JSON on stdout");
  show->add_option("--picture", show_args->picture,
                   "Write the mean face and +-sigmas along the first components of each space (.png/.svg/.pdf)");
  show->add_option("--components", show_args->components, "Components per space in the picture")
      ->capture_default_str();
  show->add_option("--sigmas", show_args->sigmas, "Standard deviations shown either side of the mean")
      ->capture_default_str();
  show->callback([show_args, &flags] { RunShow(*show_args, flags); });
}

}  // namespace expcap::cli
