// expcap caricature FACE... [--space SPACE.json] [--shape K] [--arrangement K] [--part mouth=K]
//     [--hair IMAGE] -o OUT.svg|OUT.png|OUT.pdf [--csv OUT.csv] [--json] [--sheet OUT.png]
// The eigenspace caricature of a face (caricature/caricature.h, paper 3), drawn (viz/face_drawing.h).
// One face: -o is the drawing. Several (a landmarks CSV of many images, several files, a folder):
// -o is a folder that gets one drawing per face (<name>.<--format>), and --csv one row per input
// row with the caricature's 59 points in the input's image pixels (same columns as the landmarks
// CSV; a row without a face stays success=0). --sheet: a contact sheet like the paper's Fig. 2 b-e.
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core/utils/logger.hpp>

#include "caricature_cli.h"
#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_io.h"
#include "expcap/caricature/caricature.h"
#include "expcap/caricature/eigenspace.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/normalize/canonical.h"
#include "expcap/viz/face_drawing.h"
#include "face_inputs.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

namespace fs = std::filesystem;
namespace lm = expcap::landmarks;
namespace car = expcap::caricature;

struct CaricatureArgs {
  std::vector<std::string> inputs;
  CaricatureFlags caricature;  // --space, --shape, --arrangement, --part, --rule, ... (caricature_cli.h)
  std::string output;
  std::string csv;
  std::string format = "svg";
  std::string hair;
  std::string sheet;
  std::vector<double> sheet_intensities{2.0, 3.0};
  bool side_image = false;
  bool json = false;
  bool keep_going = false;
  int64_t frame = -1;
  int size_px = 512;
  car::CaricatureOptions options;  // resolved from `caricature`
};

cv::Mat ReadImage(const fs::path& path, const std::string& option) {
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  const cv::Mat bgr = capture::ReadImage(path, cv::IMREAD_COLOR);
  Require(!bgr.empty(), option + " " + path.string() + ": cannot read the image");
  return bgr;
}

// What a face's drawing needs besides the caricature: the warped hair and the side photograph.
viz::FaceDrawingExtras DrawingExtras(const car::Caricature& c, const lm::Shape& face_in_image,
                                     const std::optional<cv::Mat>& hair_image,
                                     const std::optional<cv::Mat>& side) {
  viz::FaceDrawingExtras extras;
  if (hair_image) extras.hair = HairOnCaricature(*hair_image, face_in_image, c.in_image);
  if (side) extras.side_image_bgr = *side;
  return extras;
}

// One row of the --sheet (paper Fig. 2 b-e): the input, the eigenspace's mean face, and for each
// intensity K the caricature with the shapes alone exaggerated (arrangement 1, Fig. 2 d) and with
// shapes and arrangement (Fig. 2 e). Every cell of a row shares one page transform fitted on all
// of them, so sizes and positions compare across the row. Faces in the input's image pixels.
void AppendSheetRow(const lm::Shape& input, const std::string& label, const car::Eigenspace& space,
                    const car::CaricatureOptions& options, const std::vector<double>& intensities,
                    std::vector<cv::Mat>* frames, std::vector<std::string>* labels) {
  std::vector<std::pair<lm::Shape, std::string>> cells;
  cells.push_back({input, label});
  const lm::Affine2d image_from_canonical =
      lm::Inverse(normalize::TriangleCanonicalFromImage(input));
  cells.push_back({lm::Apply(image_from_canonical, space.mean_face), "mean face"});
  for (double k : intensities) {
    car::CaricatureOptions o = options;
    o.shape = k;
    o.arrangement = 1.0;
    cells.push_back({car::MakeCaricature(input, space, o).in_image, "shapes " + FormatNumber(k) + "x"});
    o.arrangement = k;
    cells.push_back({car::MakeCaricature(input, space, o).in_image,
                     "+ arrangement " + FormatNumber(k) + "x"});
  }
  // The page transform of the row: the bounding box of every cell's points, as two corner points.
  Eigen::Vector2d lo = input[0], hi = input[0];
  for (const auto& [shape, _] : cells) {
    for (int i = 0; i < lm::kNumPoints; ++i) {
      lo = lo.cwiseMin(shape[i]);
      hi = hi.cwiseMax(shape[i]);
    }
  }
  lm::Shape box;
  box[0] = lo;
  box[1] = hi;
  viz::FaceDrawingOptions drawing;
  drawing.width_px = 256;
  drawing.height_px = 256;
  viz::FaceDrawingExtras extras;
  extras.page_from_shape = viz::FitPageFromShape(box, drawing);
  for (const auto& [shape, text] : cells) {
    frames->push_back(viz::RenderFaceDrawing(shape, drawing, extras));
    labels->push_back(text);
  }
}

std::string UniqueName(const std::string& label, std::set<std::string>* used) {
  std::string base = label.empty() ? "face" : label;
  std::string name = base;
  for (int k = 2; used->count(name); ++k) name = base + "_" + std::to_string(k);
  used->insert(name);
  return name;
}

void RunCaricature(CaricatureArgs args, const GlobalFlags& flags) {
  const CaricatureMaker maker(args.caricature);
  args.options = maker.options();
  Require(args.size_px >= 64 && args.size_px <= 8192, "--size must be in 64..8192 pixels");
  const std::string format = Lower(args.format);
  Require(format == "svg" || format == "png" || format == "pdf", "--format " + args.format + ": expected svg, png or pdf");
  if (!args.csv.empty()) {
    RequireExtension(args.csv, {".csv"}, "--csv", "a .csv file");
    RequireOutputFolder(args.csv, "--csv");
    for (const auto& in : args.inputs) RequireNotAnInput(args.csv, in, "--csv", "input");
  }
  if (!args.sheet.empty()) {
    RequireExtension(args.sheet, {".png", ".svg", ".pdf"}, "--sheet", "a .png, .svg or .pdf file");
    RequireOutputFolder(args.sheet, "--sheet");
    for (const auto& in : args.inputs) RequireNotAnInput(args.sheet, in, "--sheet", "input");
    Require(!args.sheet_intensities.empty() && args.sheet_intensities.size() <= 6,
            "--sheet-intensities: 1 to 6 intensities");
    for (double k : args.sheet_intensities) {
      Require(std::isfinite(k) && k >= 0 && k <= 10, "--sheet-intensities: each in 0..10");
    }
  }
  std::optional<cv::Mat> hair_image;
  if (!args.hair.empty()) hair_image = ReadImage(args.hair, "--hair");

  const car::Eigenspace& space = maker.space();

  FaceInputOptions in_options;
  if (args.frame >= 0) in_options.frame = args.frame;
  in_options.keep_failures = true;
  const FaceInputs inputs = ReadFaceInputs(args.inputs, in_options);
  Require(!inputs.faces.empty(), "no face in the input");
  const bool batch = inputs.faces.size() > 1;
  if (!batch) {
    Require(inputs.faces.front().success, inputs.faces.front().name + ": no face");
    RequireExtension(args.output, {".svg", ".png", ".pdf"}, "-o", "a .svg, .png or .pdf file");
    RequireOutputFolder(args.output, "-o");
    for (const auto& in : args.inputs) RequireNotAnInput(args.output, in, "-o", "input");
  } else {
    Require(LowerExtension(args.output).empty() || fs::is_directory(args.output),
            "-o " + args.output + ": with " + std::to_string(inputs.faces.size()) +
                " faces, -o is a folder for the drawings (one per face)");
    Require(!hair_image, "--hair takes the hair of one photograph: use it with one face");
  }

  // Every caricature is made (and every error raised) before anything is written, so a failing
  // face leaves no half-written output: no drawings, no CSV.
  struct Drawn {
    car::Caricature caricature;
    viz::FaceDrawingExtras extras;
    fs::path output;
    std::optional<fs::path> side_image;
  };
  ProgressBar bar("caricature", flags.quiet || !batch);
  std::vector<lm::ImageLandmarks> rows;
  std::vector<std::optional<Drawn>> drawn;
  nlohmann::ordered_json report = nlohmann::ordered_json::array();
  std::set<std::string> used;
  std::vector<cv::Mat> sheet_frames;
  std::vector<std::string> sheet_labels;
  int done = 0, failed = 0, adjusted = 0, left_broken = 0, backed_off = 0;
  for (const FaceInput& face : inputs.faces) {
    lm::ImageLandmarks row{face.image_column, false, lm::Shape()};
    nlohmann::ordered_json entry;
    entry["face"] = face.name;
    std::optional<Drawn> d;
    if (face.success) {
      try {
        d = Drawn{car::MakeCaricature(face.shape_in_image, space, args.options), {}, {}, std::nullopt};
        const car::Caricature& c = d->caricature;
        d->output = batch ? fs::path(args.output) / (UniqueName(face.label, &used) + "." + format)
                          : fs::path(args.output);
        if (args.side_image) {
          Require(face.image.has_value(), "--side-image needs the face's photograph (give an image or a landmarks CSV)");
          // Read now so that an unreadable photograph fails before anything is written; read
          // again when drawing (a batch does not hold every photograph in memory).
          (void)ReadImage(*face.image, "--side-image");
          d->side_image = *face.image;
        }
        d->extras = DrawingExtras(c, face.shape_in_image, hair_image, std::nullopt);
        row.success = true;
        row.shape = c.in_image;
        if (!c.adjustment.before.empty()) ++adjusted;
        if (c.intensity_scale < 1.0) ++backed_off;
        entry["output"] = d->output.string();
        entry["caricature"] = nlohmann::ordered_json::parse(car::CaricatureReport(c).dump());
        if (!args.sheet.empty()) {
          AppendSheetRow(face.shape_in_image, face.label, space, args.options, args.sheet_intensities,
                         &sheet_frames, &sheet_labels);
        }
        if (!c.adjustment.ok()) {
          // Only a face whose own annotation breaks the constraints beyond repair gets here (the
          // exaggeration is backed off to the input first); drawn, but never silently.
          ++left_broken;
          bar.Finish();
          std::fprintf(stderr, "expcap: warning: %s: %zu constraint violations left after the adjustment\n",
                       face.name.c_str(), c.adjustment.after.size());
        }
      } catch (const Error& e) {
        if (!batch || !args.keep_going) throw Error(face.name + ": " + e.what());
        bar.Finish();
        std::fprintf(stderr, "expcap: warning: %s: %s; recorded as success=0\n", face.name.c_str(), e.what());
        entry["error"] = e.what();
        d.reset();
        row.success = false;
        row.shape = lm::Shape();
        ++failed;
      }
    } else {
      entry["error"] = "no face";
    }
    rows.push_back(row);
    drawn.push_back(std::move(d));
    report.push_back(entry);
    ReportProgress(bar.AsCallback(), ++done, static_cast<int64_t>(inputs.faces.size()));
  }
  bar.Finish();

  if (batch) CreateOutputFolder(args.output, "-o");
  viz::FaceDrawingOptions drawing;
  drawing.width_px = args.size_px;
  drawing.height_px = args.size_px;
  int written = 0;
  for (const auto& d : drawn) {
    if (!d) continue;
    viz::FaceDrawingExtras extras = d->extras;
    if (d->side_image) extras.side_image_bgr = ReadImage(*d->side_image, "--side-image");
    viz::WriteFaceDrawing(d->caricature.in_image, drawing, d->output, extras);
    ++written;
  }
  if (!args.sheet.empty() && !sheet_frames.empty()) {
    viz::ContactSheetOptions sheet;
    sheet.columns = 2 + 2 * static_cast<int>(args.sheet_intensities.size());
    sheet.cell_width_px = 200;
    sheet.title = "caricatures: input, mean face, shapes only, shapes + arrangement";
    viz::WriteContactSheet(sheet_frames, sheet_labels, args.sheet, sheet);
  }
  if (!args.csv.empty()) lm::WriteLandmarksCsv(rows, args.csv);
  if (args.json) {
    PrintJson(batch ? report : report.front());
  } else if (!flags.quiet) {
    std::fprintf(stderr,
                 "caricature: %d of %zu faces drawn (%d adjusted by the merge constraints, %d backed off, "
                 "%d left broken)%s -> %s\n",
                 written, inputs.faces.size(), adjusted, backed_off, left_broken,
                 failed ? (", " + std::to_string(failed) + " failed").c_str() : "", args.output.c_str());
  }
}

}  // namespace

void RegisterCaricature(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<CaricatureArgs>();
  CLI::App* cmd = app.add_subcommand(
      "caricature", "Caricature of a face: part shapes and arrangement exaggerated through eigenspaces");
  cmd->add_option("FACE", args->inputs,
                  "Face: .pts, image, track CSV/JSON (--frame), or a landmarks CSV of many faces (batch)")
      ->required();
  cmd->add_option("-o,--output", args->output,
                  "Drawing (.svg, .png, .pdf); with several faces a folder of drawings")
      ->required();
  AddCaricatureFlags(cmd, &args->caricature);
  cmd->add_option("--hair", args->hair, "Photograph of the face to take the hair from (one face only)");
  cmd->add_flag("--side-image", args->side_image, "Show the input photograph beside the drawing");
  cmd->add_option("--csv", args->csv,
                  "Also write the caricature's 59 points, image pixels (image,success,x_0..,y_0..)");
  cmd->add_option("--sheet", args->sheet,
                  "Also a contact sheet, one row per face: input, mean face, shapes only and shapes + "
                  "arrangement at each --sheet-intensities (paper Fig. 2 b-e; .png, .svg, .pdf)");
  cmd->add_option("--sheet-intensities", args->sheet_intensities, "Intensities K of the sheet's columns")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "Print the report (size ratios, factors, adjustments) as JSON");
  cmd->add_option("--frame", args->frame, "Frame index of a track file (default: the first successful)");
  cmd->add_option("--format", args->format, "Drawing format in batch mode: svg, png or pdf")
      ->capture_default_str();
  cmd->add_option("--size", args->size_px, "Drawing size in pixels (square)")->capture_default_str();
  cmd->add_flag("--keep-going", args->keep_going,
                "Batch: record a face that fails as success=0 and go on");
  cmd->callback([args, &flags] { RunCaricature(*args, flags); });
}

}  // namespace expcap::cli
