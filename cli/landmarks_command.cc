// expcap landmarks IMAGE... --csv OUT.csv [--overlay-dir DIR]: automatic 59 points for still
// images (dlib's face detector + 68-point shape predictor, mapped by shared/docs/point-scheme.md),
// one CSV row an image: image,success,x_0..x_58,y_0..y_58 (pixels of the image as decoded, EXIF
// orientation applied). A folder argument stands for the images in it, in name order.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_io.h"
#include "expcap/landmarks/image_landmarks.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/tracking/face_detector.h"
#include "expcap/viz/draw_shape.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

namespace fs = std::filesystem;
namespace lm = expcap::landmarks;

struct LandmarksArgs {
  std::vector<std::string> inputs;
  std::string csv;
  std::string overlay_dir;
  bool keep_going = false;
  tracking::FaceDetectorOptions detector;
};

// The images to process: files as given, folders expanded to their image files in name order.
std::vector<fs::path> ExpandInputs(const std::vector<std::string>& inputs) {
  return ExpandFolders(inputs, IsImagePath, "image (png, jpg, bmp, tif, webp)");
}

// A file name in the overlay folder for `image`, unique within this run.
fs::path OverlayPath(const fs::path& dir, const fs::path& image, std::set<std::string>* used) {
  std::string name = image.stem().string() + ".landmarks.png";
  for (int k = 2; used->count(name); ++k) name = image.stem().string() + "_" + std::to_string(k) + ".landmarks.png";
  used->insert(name);
  return dir / name;
}

void WriteOverlay(const fs::path& path, const cv::Mat& bgr, const std::optional<tracking::Detection>& d) {
  cv::Mat canvas = bgr.clone();
  const double scale = std::max(1.0, std::max(canvas.cols, canvas.rows) / 640.0);
  if (d) {
    cv::rectangle(canvas, d->box, cv::Scalar(0, 255, 255), static_cast<int>(std::lround(scale)));
    viz::DrawShapeOptions options;
    options.point_radius = 2.0 * scale;
    options.line_width = scale;
    viz::DrawShape(canvas, d->shape_in_image, options);
  } else {
    cv::putText(canvas, "no face", cv::Point(10, static_cast<int>(30 * scale)), cv::FONT_HERSHEY_SIMPLEX,
                0.8 * scale, cv::Scalar(0, 0, 255), static_cast<int>(std::lround(2 * scale)));
  }
  std::vector<unsigned char> png;
  Require(capture::EncodeImage(".png", canvas, png), "cannot encode overlay for '" + path.string() + "'");
  WriteFileAtomically(path, std::string(png.begin(), png.end()));
}

void RunLandmarks(const LandmarksArgs& args, const GlobalFlags& flags) {
  const std::vector<fs::path> images = ExpandInputs(args.inputs);
  // Unreadable images are reported here, once, as one line; not also by OpenCV's own logger.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  RequireOutputFolder(args.csv, "--csv");
  for (const fs::path& image : images) RequireNotAnInput(args.csv, image, "--csv", "input image");
  if (!args.overlay_dir.empty()) CreateOutputFolder(args.overlay_dir, "--overlay-dir");
  tracking::FaceLandmarkDetector detector(args.detector);

  // One row an image, in the order given; written atomically at the end (the landmarks CSV
  // format and its writer are landmarks/image_landmarks.h's).
  std::vector<lm::ImageLandmarks> rows;
  rows.reserve(images.size());

  ProgressBar bar("landmarks", flags.quiet || images.size() < 2);
  const ProgressFn progress = bar.AsCallback();
  std::set<std::string> overlay_names;
  int64_t with_face = 0, unreadable = 0, done = 0;
  for (const fs::path& image : images) {
    std::error_code ec;
    const cv::Mat bgr = fs::is_regular_file(image, ec) ? capture::ReadImage(image, cv::IMREAD_COLOR) : cv::Mat();
    std::optional<tracking::Detection> found;
    if (bgr.empty()) {
      const std::string why = fs::exists(image, ec) ? "unreadable or not an image" : "no such file";
      if (!args.keep_going) {
        throw Error("cannot read image '" + image.string() + "': " + why +
                    " (--keep-going records it as success=0 and continues)");
      }
      bar.Finish();
      std::fprintf(stderr, "expcap: warning: cannot read image '%s': %s; recorded as success=0\n",
                   image.string().c_str(), why.c_str());
      ++unreadable;
    } else {
      found = detector.DetectLargest(bgr);
      if (!args.overlay_dir.empty()) WriteOverlay(OverlayPath(args.overlay_dir, image, &overlay_names), bgr, found);
    }
    lm::ImageLandmarks& row = rows.emplace_back();
    row.image = image.string();
    row.success = found && found->shape_in_image.AllFinite();
    if (row.success) row.shape = found->shape_in_image;
    if (found) ++with_face;
    ReportProgress(progress, ++done, static_cast<int64_t>(images.size()));
  }
  bar.Finish();
  lm::WriteLandmarksCsv(rows, args.csv);
  if (!flags.quiet) {
    std::fprintf(stderr, "landmarks: %lld of %zu images with a face%s -> %s\n",
                 static_cast<long long>(with_face), images.size(),
                 unreadable ? (", " + std::to_string(unreadable) + " unreadable").c_str() : "",
                 args.csv.c_str());
  }
}

}  // namespace

void RegisterLandmarks(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<LandmarksArgs>();
  CLI::App* cmd = app.add_subcommand(
      "landmarks", "Find the 59 feature points automatically in still images (dlib)");
  cmd->add_option("IMAGE", args->inputs, "Image files, or folders of images")->required();
  cmd->add_option("--csv", args->csv, "Output CSV: image,success,x_0..x_58,y_0..y_58")->required();
  cmd->add_option("--overlay-dir", args->overlay_dir,
                  "Also write each image with its points drawn, as DIR/<name>.landmarks.png");
  cmd->add_flag("--keep-going", args->keep_going,
                "Record an unreadable image as success=0 instead of stopping with an error");
  cmd->add_option("--dlib-model", args->detector.model_path,
                  "dlib 68-point shape predictor (from the package libdlib-data)")
      ->capture_default_str();
  cmd->add_option("--upsample", args->detector.upsample,
                  "Detector up-sampling steps for small faces (each doubles the image, ~4x time)")
      ->check(CLI::Range(0, 3))
      ->capture_default_str();
  cmd->add_option("--detect-max-side", args->detector.detect_max_side,
                  "Detect on a copy downscaled to at most this many pixels (0: full size)")
      ->capture_default_str();
  cmd->callback([args, &flags] {
    args->detector.Check();
    RunLandmarks(*args, flags);
  });
}

}  // namespace expcap::cli
