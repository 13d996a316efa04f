#include "face_inputs.h"

#include <algorithm>
#include <memory>

#include <opencv2/core/utils/logger.hpp>

#include "cli_util.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_io.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/image_landmarks.h"

namespace expcap::cli {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> Expand(const std::vector<std::string>& inputs) {
  for (const auto& input : inputs) {
    std::error_code ec;
    Require(fs::exists(input, ec), "'" + input + "': no such file");
  }
  return ExpandFolders(
      inputs, [](const fs::path& p) { return LowerExtension(p) == ".pts" || IsImagePath(p); },
      ".pts file or image");
}

}  // namespace

FaceInputs ReadFaceInputs(const std::vector<std::string>& inputs, const FaceInputOptions& options,
                          const ProgressFn& progress) {
  const std::vector<fs::path> files = Expand(inputs);
  FaceInputs out;
  std::unique_ptr<tracking::FaceLandmarkDetector> detector;  // loaded on the first image
  int64_t done = 0;
  for (const fs::path& file : files) {
    const std::string ext = LowerExtension(file);
    if (IsImagePath(file)) {
      cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
      const cv::Mat bgr = capture::ReadImage(file, cv::IMREAD_COLOR);
      Require(!bgr.empty(), "cannot read image '" + file.string() + "'");
      if (!detector) detector = std::make_unique<tracking::FaceLandmarkDetector>(options.detector);
      const auto found = detector->DetectLargest(bgr);
      if (!found) {
        Require(options.skip_failures || options.keep_failures,
                "no face found in '" + file.string() + "'");
        ++out.skipped;
        if (options.keep_failures) {
          out.faces.push_back({file.string(), file, file, landmarks::Shape(), false, file.stem().string(), file.string()});
        }
      } else {
        out.faces.push_back({file.string(), file, file, found->shape_in_image, true, file.stem().string(), file.string()});
      }
    } else if (ext == ".pts") {
      out.faces.push_back({file.string(), file, std::nullopt, landmarks::ReadPts(file), true,
                           file.stem().string(), file.string()});
    } else if (ext == ".csv" && landmarks::IsLandmarksCsv(file)) {
      const auto rows = landmarks::ReadLandmarksCsv(file);
      for (size_t r = 0; r < rows.size(); ++r) {
        fs::path image = rows[r].image;
        if (image.is_relative() && !fs::exists(image)) image = file.parent_path() / image;
        const std::string name = file.string() + ":" + std::to_string(r + 2) + " (" + rows[r].image + ")";
        if (!rows[r].success) {
          Require(options.skip_failures || options.keep_failures,
                  file.string() + ":" + std::to_string(r + 2) + ": image '" + rows[r].image +
                      "' has no face");
          ++out.skipped;
          if (options.keep_failures) {
            out.faces.push_back({name, file, image, landmarks::Shape(), false,
                                 fs::path(rows[r].image).stem().string(), rows[r].image});
          }
          continue;
        }
        out.faces.push_back({name, file, image, rows[r].shape, true,
                             fs::path(rows[r].image).stem().string(), rows[r].image});
      }
    } else if (ext == ".csv" || ext == ".json") {
      const landmarks::ShapeSequence seq = landmarks::ReadAnyPoints(file);
      const landmarks::FrameRecord* chosen = nullptr;
      for (const auto& f : seq.frames) {
        if (options.frame ? f.frame_index == *options.frame : f.success) {
          chosen = &f;
          break;
        }
      }
      if (options.frame) {
        Require(chosen != nullptr, file.string() + ": has no frame " + std::to_string(*options.frame));
        Require(chosen->success, file.string() + ": frame " + std::to_string(*options.frame) +
                                     " is not a successful frame (face lost)");
      } else {
        Require(chosen != nullptr, file.string() + ": has no successful frame");
      }
      Require(seq.meta.coordinate_frame == "image",
              file.string() + ": points are in the '" + seq.meta.coordinate_frame +
                  "' frame; a face in image pixels is expected");
      out.faces.push_back({file.string() + " frame " + std::to_string(chosen->frame_index), file,
                           std::nullopt, chosen->shape, true,
                           file.stem().string() + "_" + std::to_string(chosen->frame_index), file.string()});
    } else {
      throw Error("'" + file.string() + "': unknown kind of face file (expected .pts, .csv, "
                  ".json or an image)");
    }
    Require(out.faces.empty() || !out.faces.back().success ||
                out.faces.back().shape_in_image.AllFinite(),
            out.faces.empty() ? "" : out.faces.back().name + ": a point is not finite");
    ReportProgress(progress, ++done, static_cast<int64_t>(files.size()));
  }
  return out;
}

}  // namespace expcap::cli
