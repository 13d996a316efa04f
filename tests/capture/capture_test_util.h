// Shared by the capture tests: generated clips with known content, PSNR, and ffprobe's view.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/capture/video_writer.h"
#include "test_support.h"

namespace expcap::capture::testing {

// Frame i of a moving textured pattern: a luminance texture (two crossed gratings) drifting by a
// few pixels a frame under a smooth colour tint, a bright disc crossing the image and the frame
// number drawn as text, so consecutive frames differ everywhere and a wrong frame (seek,
// reordering) is easy to detect. Detail is in luminance and colour varies slowly, as in camera
// footage of faces: 4:2:0 chroma subsampling alone then costs little (> 45 dB), and the PSNR
// measured is that of the codec.
inline cv::Mat PatternFrame(int width, int height, int i) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < width; ++x) {
      const double luma = 128 + 45 * std::sin(0.21 * (x + 3 * i) + 0.07 * y) +
                          30 * std::cos(0.17 * (y - 2 * i) - 0.05 * x);
      const double u = static_cast<double>(x) / width, v = static_cast<double>(y) / height;
      const double tint_b = 30 * std::cos(3.0 * u + 0.05 * i),
                   tint_r = 30 * std::sin(2.5 * v + 1.0);
      row[x] = cv::Vec3b(cv::saturate_cast<uchar>(luma + tint_b),
                         cv::saturate_cast<uchar>(luma - 0.3 * (tint_b + tint_r)),
                         cv::saturate_cast<uchar>(luma + tint_r));
    }
  }
  const cv::Point centre((5 * i) % width,
                         height / 2 + static_cast<int>(height / 4 * std::sin(0.3 * i)));
  cv::circle(bgr, centre, std::max(4, height / 8), cv::Scalar(225, 235, 240), cv::FILLED,
             cv::LINE_AA);
  cv::putText(bgr, std::to_string(i), cv::Point(4, height - 6), cv::FONT_HERSHEY_SIMPLEX,
              std::max(0.4, height / 200.0), cv::Scalar(250, 250, 250), 1, cv::LINE_AA);
  return bgr;
}

inline std::vector<cv::Mat> PatternFrames(int width, int height, int count) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < count; ++i) frames.push_back(PatternFrame(width, height, i));
  return frames;
}

// Writes the frames and returns the encoder used.
inline std::string WriteClip(const std::filesystem::path& path, const std::vector<cv::Mat>& frames,
                             const VideoWriterOptions& options = {}) {
  auto writer = VideoWriter::Open(path, frames.at(0).cols, frames.at(0).rows, options);
  for (const auto& f : frames) writer->Write(f);
  writer->Close();
  return writer->codec_used();
}

// PSNR in dB of `b` against the reference `a` (8-bit); 100 when identical.
inline double Psnr(const cv::Mat& a, const cv::Mat& b) {
  const double mse = cv::norm(a, b, cv::NORM_L2SQR) / static_cast<double>(a.total() * a.channels());
  return mse <= 1e-10 ? 100.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

inline bool HaveFfprobe() { return expcap::testing::RunCommand("ffprobe -version").exit_code == 0; }

// ffprobe's JSON for the first video stream and the format (-count_frames adds nb_read_frames).
inline nlohmann::json Ffprobe(const std::filesystem::path& path, bool count_frames) {
  const std::string cmd =
      std::string("ffprobe -v error ") + (count_frames ? "-count_frames " : "") +
      "-select_streams v:0 -show_streams -show_format -of json '" + path.string() + "'";
  const auto r = expcap::testing::RunCommand(cmd);
  EXPECT_EQ(r.exit_code, 0) << cmd << "\n" << r.err;
  return nlohmann::json::parse(r.out);
}

// "30000/1001" -> 29.97
inline double ParseRational(const std::string& text) {
  const auto slash = text.find('/');
  if (slash == std::string::npos) return std::stod(text);
  const double den = std::stod(text.substr(slash + 1));
  return den == 0 ? 0.0 : std::stod(text.substr(0, slash)) / den;
}

}  // namespace expcap::capture::testing
