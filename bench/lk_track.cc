// The OpenCV pyramidal Lucas-Kanade baseline of bench/compare.sh as a whole run: dlib's detector
// gives the first frame's 59 points, calcOpticalFlowPyrLK (OpenCV's defaults: 21x21 window, 3
// levels) carries them from frame to frame, the track CSV is written like `expcap track --csv`.
// Points LK loses keep their last position; a frame is success = 0 only when half the points are
// lost. Prints "frames ms_per_frame_tracking" on stdout.
//   lk_track VIDEO OUT.csv
#include <chrono>
#include <cstdio>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "expcap/base/error.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/landmarks/formats.h"
#include "expcap/tracking/face_detector.h"

int main(int argc, char** argv) {
  using namespace expcap;
  if (argc != 3) {
    std::fprintf(stderr, "usage: lk_track VIDEO OUT.csv\n");
    return 2;
  }
  try {
    auto source = capture::OpenFrameSource(argv[1]);
    landmarks::TrackCsvWriter out(argv[2]);
    capture::Frame frame;
    Require(source->Read(&frame), "no frame");
    tracking::FaceLandmarkDetector detector;
    const auto found = detector.DetectLargest(frame.bgr);
    Require(found.has_value(), "no face in the first frame");
    std::vector<cv::Point2f> pts;
    for (const auto& p : found->shape_in_image.points) {
      pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    cv::Mat prev, next;
    cv::cvtColor(frame.bgr, prev, cv::COLOR_BGR2GRAY);
    const auto write = [&](const capture::Frame& f, bool ok) {
      landmarks::FrameRecord r;
      r.frame_index = f.index;
      r.timestamp_s = f.timestamp_s;
      r.success = ok;
      r.confidence = ok ? 1.0 : 0.0;
      for (int i = 0; i < landmarks::kNumPoints; ++i) {
        r.shape[i] = ok ? Eigen::Vector2d(pts[static_cast<size_t>(i)].x, pts[static_cast<size_t>(i)].y)
                        : Eigen::Vector2d::Constant(std::nan(""));
      }
      out.Append(r);
    };
    write(frame, true);
    double ms = 0;
    int64_t frames = 1;
    std::vector<cv::Point2f> moved;
    std::vector<uchar> status;
    std::vector<float> err;
    while (source->Read(&frame)) {
      const auto t0 = std::chrono::steady_clock::now();
      cv::cvtColor(frame.bgr, next, cv::COLOR_BGR2GRAY);
      cv::calcOpticalFlowPyrLK(prev, next, pts, moved, status, err);
      int lost = 0;
      for (size_t k = 0; k < pts.size(); ++k) {
        if (status[k]) {
          pts[k] = moved[k];
        } else {
          ++lost;
        }
      }
      std::swap(prev, next);
      ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      write(frame, lost < landmarks::kNumPoints / 2);
      ++frames;
    }
    out.Commit();
    std::printf("%lld %.4f\n", static_cast<long long>(frames), ms / frames);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lk_track: %s\n", e.what());
    return 1;
  }
  return 0;
}
