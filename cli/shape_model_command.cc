// expcap shape-model build FACES... -o MODEL.json: the 59-point point distribution model
// (landmarks/shape_model.h) the tracker uses to keep its points a plausible face: Procrustes
// alignment of the training faces and a PCA of the aligned shapes.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/shape_model.h"
#include "face_inputs.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct ShapeModelArgs {
  std::vector<std::string> inputs;
  std::string output;
  int64_t frame = -1;
  int max_components = 40;
  double explained = 0.98;
  int digits = 8;
  std::string provenance;
  bool json = false;
};

void RunBuild(const ShapeModelArgs& args, const GlobalFlags& flags) {
  RequireExtension(args.output, {".json"}, "-o", "a .json file");
  RequireOutputFolder(args.output, "-o");
  for (const auto& in : args.inputs) RequireNotAnInput(args.output, in, "-o", "input");
  FaceInputOptions in_options;
  if (args.frame >= 0) in_options.frame = args.frame;
  landmarks::PdmOptions options;
  options.pca.max_components = args.max_components;
  options.pca.max_explained_fraction = args.explained;
  options.Check();
  // Fewer than 4 digits round a PCA beyond what its reader accepts (variances over the total).
  Require(args.digits == 0 || (args.digits >= 4 && args.digits <= 17),
          "--digits must be 0 (exact) or in 4..17");

  ProgressBar bar("reading faces", flags.quiet);
  const FaceInputs faces = ReadFaceInputs(args.inputs, in_options, bar.AsCallback());
  bar.Finish();
  std::vector<landmarks::Shape> shapes;
  for (const auto& f : faces.faces) shapes.push_back(f.shape_in_image);
  const std::string provenance =
      args.provenance.empty()
          ? std::to_string(shapes.size()) + " faces given to expcap shape-model build"
          : args.provenance;
  const auto model =
      landmarks::PointDistributionModel::Build(shapes, options).WithProvenance(provenance);
  model.Save(args.output, args.digits);
  const auto& pca = model.pca();
  if (args.json) {
    nlohmann::ordered_json j;
    j["output"] = args.output;
    j["faces"] = shapes.size();
    j["skipped"] = faces.skipped;
    j["components"] = pca.num_components();
    j["explained"] = pca.ExplainedFractions().sum();
    nlohmann::ordered_json v = nlohmann::ordered_json::array();
    for (Eigen::Index c = 0; c < pca.num_components(); ++c) v.push_back(pca.ExplainedFractions()[c]);
    j["explained_per_component"] = v;
    PrintJson(j);
  } else if (!flags.quiet) {
    std::fprintf(stderr, "shape-model: %zu faces (%d skipped), %d components explain %.1f %% -> %s\n",
                 shapes.size(), faces.skipped, pca.num_components(),
                 100.0 * pca.ExplainedFractions().sum(), args.output.c_str());
  }
}

}  // namespace

void RegisterShapeModel(CLI::App& app, const GlobalFlags& flags) {
  CLI::App* group = app.add_subcommand("shape-model", "The 59-point shape model (PDM) of the tracker");
  group->require_subcommand(1);
  auto args = std::make_shared<ShapeModelArgs>();
  CLI::App* build = group->add_subcommand("build", "Build a shape model from faces");
  build->add_option("FACES", args->inputs,
                    "Faces: .pts, landmarks CSV, track CSV/JSON (with --frame), images, folders")
      ->required();
  build->add_option("-o,--output", args->output, "Output model (.json)")->required();
  build->add_option("--frame", args->frame, "Frame index to take from track files (default: first successful)");
  build->add_option("--max-components", args->max_components, "Most PCA components kept")
      ->check(CLI::Range(1, 118))
      ->capture_default_str();
  build->add_option("--explained", args->explained,
                    "Stop adding components once they explain this fraction of the variance")
      ->check(CLI::Range(0.01, 1.0))
      ->capture_default_str();
  build->add_option("--digits", args->digits,
                    "Significant digits of the numbers in the file (0: exact)")
      ->capture_default_str();
  build->add_option("--provenance", args->provenance, "Where the faces came from (kept in the file)");
  build->add_flag("--json", args->json, "Print a summary as JSON on stdout");
  build->callback([args, &flags] { RunBuild(*args, flags); });
}

}  // namespace expcap::cli
