// expcap eigenspace build FACES... -o SPACE.json: the eigenspaces of the part shapes and of the
// part arrangement (caricature/eigenspace.h, paper 3.1-3.2) of a population of faces.
// expcap eigenspace show SPACE.json [--json] [--picture OUT.png]: variance per component and
// space, and a picture of the mean face and of +-2 sigma along the first components.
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
