#include "expcap/tracking/face_detector.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <dlib/serialize.h>
#include <opencv2/imgproc.hpp>

#include "expcap/base/data_path.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/tracking/shape_cascade.h"

namespace expcap::tracking {
namespace {

namespace lm = expcap::landmarks;

// DlibBoxFromShape's points: the outer and inner eye corners and the nose (bridge to base),
// which neither the mouth, nor the brows, nor a turn of the head move much relative to each
// other; and where dlib's 68-point predictor (shape_predictor_68_face_landmarks.dat) places them
// in the unit square of a detector box: its mean shape, the starting shape of every fit
// (iBUG points 36, 39, 42, 45, 27, 29-35; test FaceDetector.BoxPointsAreThePredictorsMeanShape).
struct BoxPoint {
  int expcap_index;
  double x, y;  // in the box's unit square
};
constexpr std::array<BoxPoint, 12> kBoxPoints = {{{lm::kOuterEyeCornerLeft, 0.213870, 0.315571},
                                                  {lm::kInnerEyeCornerLeft, 0.379375, 0.327564},
                                                  {lm::kInnerEyeCornerRight, 0.620667, 0.327560},
                                                  {lm::kOuterEyeCornerRight, 0.786169, 0.315570},
                                                  {27, 0.500021, 0.305547},
                                                  {28, 0.500015, 0.465222},
                                                  {29, 0.500011, 0.547027},
                                                  {30, 0.404506, 0.602343},
                                                  {31, 0.450375, 0.619234},
                                                  {32, 0.500013, 0.633663},
                                                  {33, 0.549654, 0.619236},
                                                  {34, 0.595526, 0.602348}}};
// Side of the boxes dlib's frontal face detector reports in the pyramid level where it finds a face
// (its 80x80-pixel window less the padding), pixels of that level: 73 on every face of the tests'
// real and generated frames (DetectNear).
constexpr double kNativeBoxSide = 73.0;
// DetectNear scans the levels of faces of these multiples of the expected box's side: the box of
// a track's points is within ~8 % (1 sd) of the detector's (tests/tracking/face_detector_test.cc).
constexpr double kNearSmallest = 0.8;
constexpr double kNearLargest = 1.5;

std::shared_ptr<const ShapeCascade> LoadShapePredictor(const std::filesystem::path& path) {
  auto model = ShapeCascade::Load(path);
  if (model->num_parts() != lm::kNumIbugPoints) {
    throw Error("dlib model '" + path.string() + "' predicts " + std::to_string(model->num_parts()) +
                " points, expected the 68-point iBUG model (shape_predictor_68_face_landmarks.dat)");
  }
  return model;
}

// dlib's frontal face detector: from frontal_face_detector.dat (written by the build,
// tracking/src/write_face_detector_main.cc; ~5 ms to read) in the build's models folder or the
// installed share/expcap, else decoded from dlib's compressed copy in its headers (0.3-0.4 s CPU).
dlib::frontal_face_detector LoadFrontalFaceDetector() {
  std::vector<std::filesystem::path> candidates = {EXPCAP_BUILD_MODELS_DIR};
  for (const auto& dir : DataSearchPath()) candidates.push_back(dir);
  for (const auto& dir : candidates) {
    const std::filesystem::path file = dir / "frontal_face_detector.dat";
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) continue;
    try {
      dlib::frontal_face_detector d;
      dlib::deserialize(file.string()) >> d;
      if (d.num_detectors() > 0) return d;
    } catch (const std::exception&) {
      // Damaged or from another dlib: fall through to the embedded detector.
    }
  }
  return dlib::get_frontal_face_detector();
}

void RequireImage(const cv::Mat& image, const char* what) {
  Require(!image.empty(), std::string(what) + ": empty image");
  Require(image.type() == CV_8UC3 || image.type() == CV_8UC1,
          std::string(what) + ": expected an 8-bit BGR or gray image, got OpenCV type " +
              std::to_string(image.type()));
}

}  // namespace

std::filesystem::path DefaultDlibModelPath() { return EXPCAP_DLIB_MODEL; }

void FaceDetectorOptions::Check() const {
  Require(detect_max_side == 0 || detect_max_side >= 80,
          "face detector: detect_max_side must be 0 (no downscaling) or >= 80 pixels, got " +
              std::to_string(detect_max_side));
  Require(upsample >= 0 && upsample <= 3,
          "face detector: upsample must be in 0..3, got " + std::to_string(upsample));
  Require(std::isfinite(adjust_threshold) && std::abs(adjust_threshold) <= 10.0,
          "face detector: adjust_threshold must be in [-10, 10], got " + std::to_string(adjust_threshold));
}

struct FaceLandmarkDetector::Impl {
  std::shared_ptr<const ShapeCascade> predictor;
  // The HOG detector, made on the first detection (a run that never detects does not pay for
  // it), kept process-wide; each object copies it (the copy holds the scratch).
  std::optional<dlib::frontal_face_detector> detector;
  dlib::frontal_face_detector& Detector() {
    if (!detector) {
      static const dlib::frontal_face_detector decoded = LoadFrontalFaceDetector();
      detector = decoded;
    }
    return *detector;
  }

  // The HOG detector scanning one pyramid level, the picture it is given (DetectNear), made on
  // its first use from the whole one.
  std::optional<dlib::frontal_face_detector> one_level;
  dlib::frontal_face_detector& OneLevelDetector() {
    if (!one_level) {
      const dlib::frontal_face_detector& full = Detector();
      dlib::frontal_face_detector::image_scanner_type scanner;
      scanner.copy_configuration(full.get_scanner());
      scanner.set_max_pyramid_levels(1);
      std::vector<dlib::frontal_face_detector::feature_vector_type> w;
      for (unsigned long i = 0; i < full.num_detectors(); ++i) w.push_back(full.get_w(i));
      one_level.emplace(scanner, full.get_overlap_tester(), w);
    }
    return *one_level;
  }

  // The shape predictor on the full-resolution image, sub-pixel (shape_cascade.h).
  lm::Shape Predict(const cv::Mat& image, const cv::Rect& box) const {
    return lm::ShapeFromIbug68(predictor->Fit(image, box));
  }
};

FaceLandmarkDetector::FaceLandmarkDetector(const FaceDetectorOptions& options) : options_(options) {
  options_.Check();
  auto predictor = LoadShapePredictor(options_.model_path);  // first: a missing model fails fast
  impl_ = std::make_unique<Impl>();
  impl_->predictor = std::move(predictor);
}

FaceLandmarkDetector::~FaceLandmarkDetector() = default;
FaceLandmarkDetector::FaceLandmarkDetector(FaceLandmarkDetector&&) noexcept = default;
FaceLandmarkDetector& FaceLandmarkDetector::operator=(FaceLandmarkDetector&&) noexcept = default;

namespace {

// The gray picture the HOG detector scans: the image converted once, scaled by `scale`.
cv::Mat ScaledGray(const cv::Mat& image, double scale) {
  cv::Mat gray;
  if (image.type() == CV_8UC3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  if (scale == 1.0) return gray;
  const cv::Size size(std::max(1, static_cast<int>(std::lround(gray.cols * scale))),
                      std::max(1, static_cast<int>(std::lround(gray.rows * scale))));
  cv::Mat scaled;
  cv::resize(gray, scaled, size, 0, 0, scale < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
  return scaled;
}

// Detections in the scanned picture's pixels -> boxes in the image's (sx, sy: scanned / image).
std::vector<std::pair<cv::Rect, double>> BoxesInImage(const std::vector<dlib::rect_detection>& dets,
                                                      double sx, double sy) {
  std::vector<std::pair<cv::Rect, double>> out;
  out.reserve(dets.size());
  for (const auto& d : dets) {
    const dlib::rectangle& r = d.rect;
    const double x0 = r.left() / sx, y0 = r.top() / sy;
    const double x1 = (r.right() + 1) / sx, y1 = (r.bottom() + 1) / sy;
    const cv::Rect box(static_cast<int>(std::lround(x0)), static_cast<int>(std::lround(y0)),
                       std::max(1, static_cast<int>(std::lround(x1 - x0))),
                       std::max(1, static_cast<int>(std::lround(y1 - y0))));
    out.emplace_back(box, d.detection_confidence);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}

}  // namespace

double FaceLandmarkDetector::ScanScale(const cv::Mat& image) const {
  const int max_side = std::max(image.cols, image.rows);
  const double up = std::pow(2.0, options_.upsample);
  if (options_.detect_max_side > 0 && max_side > options_.detect_max_side) {
    return up * static_cast<double>(options_.detect_max_side) / max_side;
  }
  return up;
}

std::vector<std::pair<cv::Rect, double>> FaceLandmarkDetector::DetectBoxes(const cv::Mat& image) {
  RequireImage(image, "face detection");
  // Detection runs on gray: dlib's HOG takes the strongest gradient over the colour channels, so
  // gray computes one gradient instead of three, and finds the same faces on the real clips
  // (tests/tracking/face_detector_test.cc, GrayInputGivesSameFaces).
  auto run = [&](double scale) {
    const cv::Mat scaled = ScaledGray(image, scale);
    std::vector<dlib::rect_detection> dets;
    const dlib::cv_image<unsigned char> view(scaled);
    impl_->Detector()(view, dets, options_.adjust_threshold);
    return BoxesInImage(dets, static_cast<double>(scaled.cols) / image.cols,
                        static_cast<double>(scaled.rows) / image.rows);
  };
  const double up = std::pow(2.0, options_.upsample);
  const double scale = ScanScale(image);
  auto found = run(scale);
  if (found.empty() && scale < up && options_.retry_full_resolution) found = run(up);
  return found;
}

std::optional<Detection> FaceLandmarkDetector::DetectNear(const cv::Mat& image,
                                                          const cv::Rect& expected_box_in_image) {
  RequireImage(image, "face detection");
  const cv::Mat scaled = ScaledGray(image, ScanScale(image));
  const double sx = static_cast<double>(scaled.cols) / image.cols;
  const double sy = static_cast<double>(scaled.rows) / image.rows;
  const double side =
      std::sqrt(sx * sy * static_cast<double>(expected_box_in_image.area()));  // scanned px
  std::optional<Detection> best;
  if (side >= 1.0) {
    // dlib's frontal detector reports a box of ~kNativeBoxSide px in the pyramid level it finds
    // the face in; level l of pyramid_down<6> is (5/6)^l of the scanned picture. The levels that
    // see faces of kNearSmallest-kNearLargest x the expected side are scanned, one at a time, on
    // pictures made as dlib makes them (pyramid_down<6> of the previous level; none under 64 px,
    // as dlib), so each detection's integer box in its level, mapped up those levels and
    // rounded, is the box the whole pyramid reports; then dlib's non-maximum suppression over
    // the levels (best score first, dropping what overlaps a kept box).
    // The pyramid level at which dlib finds a face of this side (scanned picture px).
    const auto level_of = [](double face_side) {
      return std::log(face_side / kNativeBoxSide) / std::log(6.0 / 5.0);
    };
    const int lo = std::max(0, static_cast<int>(std::floor(level_of(kNearSmallest * side))));
    const int hi = std::max(lo, static_cast<int>(std::ceil(level_of(kNearLargest * side))));
    const dlib::pyramid_down<6> pyr;
    const dlib::cv_image<unsigned char> view(scaled);
    dlib::array2d<unsigned char> level_picture, next;
    dlib::frontal_face_detector& one_level = impl_->OneLevelDetector();
    std::vector<dlib::rect_detection> found;
    for (int l = 0; l <= hi; ++l) {
      if (l == 1) pyr(view, level_picture);
      if (l > 1) {
        pyr(level_picture, next);
        dlib::swap(level_picture, next);
      }
      if (l > 0 && (level_picture.nc() < 64 || level_picture.nr() < 64)) break;
      if (l < lo) continue;
      std::vector<dlib::rect_detection> dets;
      if (l == 0) {
        one_level(view, dets, options_.adjust_threshold);
      } else {
        one_level(level_picture, dets, options_.adjust_threshold);
      }
      for (auto& d : dets) {
        d.rect = pyr.rect_up(dlib::drectangle(d.rect), static_cast<unsigned>(l));
        found.push_back(d);
      }
    }
    std::sort(found.begin(), found.end(), [](const auto& x, const auto& y) {
      return x.detection_confidence > y.detection_confidence;
    });
    const dlib::test_box_overlap overlaps = impl_->Detector().get_overlap_tester();
    std::vector<dlib::rect_detection> dets;
    for (const auto& d : found) {
      const auto covers = [&](const dlib::rect_detection& kept) {
        return overlaps(kept.rect, d.rect);
      };
      if (std::none_of(dets.begin(), dets.end(), covers)) dets.push_back(d);
    }
    const auto boxes = BoxesInImage(dets, sx, sy);
    double best_overlap = 0.0;
    for (const auto& [box, score] : boxes) {
      const double inter = (box & expected_box_in_image).area();
      const double iou = inter / (box.area() + expected_box_in_image.area() - inter);
      if (iou > best_overlap) {
        best_overlap = iou;
        best.emplace();
        best->box = box;
        best->score = score;
      }
    }
  }
  if (!best) return DetectLargest(image);
  best->shape_in_image = impl_->Predict(image, best->box);
  return best;
}

std::vector<Detection> FaceLandmarkDetector::Detect(const cv::Mat& image) {
  const auto boxes = DetectBoxes(image);
  std::vector<Detection> out;
  out.reserve(boxes.size());
  for (const auto& [box, score] : boxes) {
    Detection d;
    d.box = box;
    d.score = score;
    d.shape_in_image = impl_->Predict(image, box);
    out.push_back(std::move(d));
  }
  return out;
}

std::optional<Detection> FaceLandmarkDetector::DetectLargest(const cv::Mat& image) {
  const auto boxes = DetectBoxes(image);
  if (boxes.empty()) return std::nullopt;
  const auto it = std::max_element(boxes.begin(), boxes.end(), [](const auto& a, const auto& b) {
    return a.first.area() < b.first.area();
  });
  Detection d;
  d.box = it->first;
  d.score = it->second;
  d.shape_in_image = impl_->Predict(image, d.box);
  return d;
}

Detection FaceLandmarkDetector::Refit(const cv::Mat& image, const cv::Rect& box_in_image) const {
  RequireImage(image, "face refit");
  Require(box_in_image.width > 0 && box_in_image.height > 0 &&
              (box_in_image & cv::Rect(0, 0, image.cols, image.rows)).area() > 0,
          "face refit: box (" + std::to_string(box_in_image.x) + "," + std::to_string(box_in_image.y) +
              " " + std::to_string(box_in_image.width) + "x" + std::to_string(box_in_image.height) +
              ") does not overlap the " + std::to_string(image.cols) + "x" +
              std::to_string(image.rows) + " image");
  Detection d;
  d.box = box_in_image;
  d.score = 0.0;
  d.shape_in_image = impl_->Predict(image, box_in_image);
  return d;
}

cv::Rect DlibBoxFromShape(const landmarks::Shape& s) {
  // The box whose mean shape lies best on the face's box points: least squares over a scale and
  // a translation, the scale taken with the face's in-plane rotation (|sum of the complex
  // products| / sum of squares), so a tilted face keeps its size. The predictor's output follows
  // its box; a box from the outer eye corners' distance alone (1.68 IOD, until session 9) shrank
  // with a turn of the head (cos 20 deg) and moved with an opening mouth, and the fits from it
  // shrank the face further: generated surprised, talking, turning faces went 18 % IOD from dlib
  // per frame, their chin into the mouth (bench/README.md).
  Eigen::Vector2d mean_in_box = Eigen::Vector2d::Zero(), mean_in_image = Eigen::Vector2d::Zero();
  for (const BoxPoint& p : kBoxPoints) {
    Require(s[p.expcap_index].allFinite(),
            "face box from points: eye corners and nose points must be finite");
    mean_in_box += Eigen::Vector2d(p.x, p.y);
    mean_in_image += s[p.expcap_index];
  }
  mean_in_box /= static_cast<double>(kBoxPoints.size());
  mean_in_image /= static_cast<double>(kBoxPoints.size());
  double dot = 0.0, cross = 0.0, norm2 = 0.0;
  for (const BoxPoint& p : kBoxPoints) {
    const Eigen::Vector2d a = Eigen::Vector2d(p.x, p.y) - mean_in_box;
    const Eigen::Vector2d b = s[p.expcap_index] - mean_in_image;
    dot += a.dot(b);
    cross += a.x() * b.y() - a.y() * b.x();
    norm2 += a.squaredNorm();
  }
  const double side = std::hypot(dot, cross) / norm2;  // pixels
  Require(side > 2.0, "face box from points: eye corners and nose coincide (box side " +
                          std::to_string(side) + " px)");
  // dlib maps the unit square onto the box's first and last pixels (width - 1 apart).
  const Eigen::Vector2d corner = mean_in_image - side * mean_in_box;
  const int width = static_cast<int>(std::lround(side)) + 1;
  return cv::Rect(static_cast<int>(std::lround(corner.x())), static_cast<int>(std::lround(corner.y())),
                  width, width);
}

std::optional<landmarks::Shape> Redetect(FaceLandmarkDetector& detector, const cv::Mat& image,
                                         const std::optional<landmarks::Shape>& last_in_image) {
  const bool near = last_in_image && last_in_image->AllFinite() &&
                    last_in_image->InterOcularDistance() > 1.0;
  const auto found = near ? detector.DetectNear(image, DlibBoxFromShape(*last_in_image))
                          : detector.DetectLargest(image);
  if (!found) return std::nullopt;
  return found->shape_in_image;
}

}  // namespace expcap::tracking
