// Automatic feature points for a frame: dlib's frontal HOG face detector followed by dlib's
// 68-point shape predictor (Kazemi & Sullivan's regression-tree cascade, model file from the
// Debian package libdlib-data), mapped to expcap's 59 points (shared/docs/point-scheme.md). It
// gives the first-frame points the paper specifies by hand (6.1: "59 feature points are first
// specified ... in the first frame"), re-detects a lost face, and is the per-frame baseline.
//
// The predictor is evaluated by ShapeCascade (shape_cascade.h: sub-pixel points, a faster loader).
// Thread-safety: the shape-predictor model (~65 MB of trees) is immutable, loaded once per process and
// path, and shared by all detectors. A FaceLandmarkDetector itself holds scratch state of the HOG
// detector: use one object per thread (constructing a second one for an already loaded model is
// cheap); its methods must not be called concurrently on the same object.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "expcap/landmarks/shape.h"

namespace expcap::tracking {

// The model path configured at build time (CMake cache variable EXPCAP_DLIB_MODEL).
std::filesystem::path DefaultDlibModelPath();

struct FaceDetectorOptions {
  std::filesystem::path model_path = DefaultDlibModelPath();
  // HOG detection runs on a copy whose longer side is at most this many pixels (0: never
  // downscale); boxes are mapped back to the original frame. dlib's detector finds faces of at
  // least ~80x80 pixels at the scale it sees, so 480 keeps faces of ~1/6 of the frame.
  int detect_max_side = 480;
  // Pyramid up-sampling steps of the detector (each doubles the image it sees) for small faces;
  // costs ~4x time per step.
  int upsample = 0;
  // When nothing is found on the downscaled copy, try again at full resolution.
  bool retry_full_resolution = true;
  // Added to dlib's detection threshold: negative finds more (weaker) faces, positive fewer.
  double adjust_threshold = 0.0;
  void Check() const;  // Throws expcap::Error naming the offending field.
};

struct Detection {
  cv::Rect box;                    // face box in image pixels (dlib's detector convention)
  double score = 0.0;              // HOG detector score (larger = surer); 0 for Refit results
  landmarks::Shape shape_in_image; // 59 points, image pixels, sub-pixel (shape_cascade.h)
};

class FaceLandmarkDetector {
 public:
  // Loads (or reuses) the shape predictor. Throws expcap::Error if the model file is missing or
  // unreadable, saying to install libdlib-data or pass another path.
  explicit FaceLandmarkDetector(const FaceDetectorOptions& options = {});
  ~FaceLandmarkDetector();
  FaceLandmarkDetector(FaceLandmarkDetector&&) noexcept;
  FaceLandmarkDetector& operator=(FaceLandmarkDetector&&) noexcept;

  // All faces in an 8-bit BGR (or gray) image, best score first; empty when there is none.
  // Throws expcap::Error for an empty image or another pixel type.
  std::vector<Detection> Detect(const cv::Mat& image);
  // The face with the largest box, or nullopt.
  std::optional<Detection> DetectLargest(const cv::Mat& image);
  // Only the shape predictor, in a given box (image pixels): the fast path for per-frame
  // tracking and re-fitting. The box must overlap the image.
  Detection Refit(const cv::Mat& image, const cv::Rect& box_in_image) const;
  // Face boxes only (no shape), best first.
  std::vector<std::pair<cv::Rect, double>> DetectBoxes(const cv::Mat& image);
  // The face nearest a box where one is expected (a lost track's last box, DlibBoxFromShape):
  // the detector scans only the pyramid levels at which faces of 0.8-1.5x that box's side are
  // found, on the same pyramid images DetectBoxes builds (dlib's own down-sampling, repeated), so
  // such a face comes out with the box and score DetectBoxes gives it, at a fraction of the cost
  // (~1/3 for a face of ~250 px in a 480 px frame; bench/dlib_bench, detect-near). The detection
  // overlapping `expected_box_in_image` most; when none overlaps, DetectLargest on the whole
  // pyramid.
  std::optional<Detection> DetectNear(const cv::Mat& image, const cv::Rect& expected_box_in_image);

  const FaceDetectorOptions& options() const { return options_; }

 private:
  // The scale of the picture the HOG detector scans over the image (detect_max_side, upsample).
  double ScanScale(const cv::Mat& image) const;
  struct Impl;
  FaceDetectorOptions options_;
  std::unique_ptr<Impl> impl_;
};

// A box in the convention of dlib's face detector for a face with these points (image pixels):
// the box in which the predictor's mean shape (its starting shape) lies best on the face's eye
// corners and nose, so that Refit(image, DlibBoxFromShape(previous_shape)) keeps tracking a face
// whatever its mouth, brows or turn do. Throws expcap::Error if those points are not finite or
// coincide.
cv::Rect DlibBoxFromShape(const landmarks::Shape& shape_in_image);

// The face's points for a tracker that lost it (track_video.h, Redetector): DetectNear the box of
// its last shape, or DetectLargest when there is none (the first frame) or it is not finite.
std::optional<landmarks::Shape> Redetect(FaceLandmarkDetector& detector, const cv::Mat& image,
                                         const std::optional<landmarks::Shape>& last_in_image);

}  // namespace expcap::tracking
