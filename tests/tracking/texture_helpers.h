// Test helpers for the matcher and tracker cores: a textured image and a shape on it, moved by
// known similarities, so that ground truth is exact (no synthetic-face renderer needed).
#pragma once

#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/landmarks/shape.h"

namespace expcap::tracking::testing {

// Blurred random texture (8-bit gray or BGR), deterministic per seed: corners everywhere, so
// every block has a unique best match.
inline cv::Mat Texture(int width, int height, uint64_t seed, double blur_sigma = 1.5,
                       bool bgr = false) {
  cv::RNG rng(seed);
  cv::Mat noise(height, width, CV_32F);
  rng.fill(noise, cv::RNG::UNIFORM, 0.0, 255.0);
  cv::GaussianBlur(noise, noise, cv::Size(), blur_sigma);
  cv::normalize(noise, noise, 20, 235, cv::NORM_MINMAX);
  cv::Mat gray;
  noise.convertTo(gray, CV_8U);
  if (!bgr) return gray;
  cv::Mat out;
  cv::cvtColor(gray, out, cv::COLOR_GRAY2BGR);
  return out;
}

// 59 points on an 8-column grid with `spacing` px, centred at `centre`; the eye-corner points get
// distinct positions like any other (all that matters to the tracker core).
inline landmarks::Shape GridShape(const Eigen::Vector2d& centre, double spacing) {
  landmarks::Shape s;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    s[i] = centre + spacing * Eigen::Vector2d(i % 8 - 3.5, i / 8 - 3.5);
  }
  return s;
}

// Similarity about `pivot`: rotation (deg), scale, then translation (px).
inline landmarks::Affine2d Similarity(const Eigen::Vector2d& pivot, double angle_deg, double scale,
                                      const Eigen::Vector2d& translation) {
  const double a = angle_deg * M_PI / 180.0;
  Eigen::Matrix2d r;
  r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  r *= scale;
  landmarks::Affine2d t;
  t.leftCols<2>() = r;
  t.col(2) = pivot + translation - r * pivot;
  return t;
}

// The texture moved by `image_from_texture` (bilinear), same size.
inline cv::Mat Warp(const cv::Mat& texture, const landmarks::Affine2d& image_from_texture) {
  cv::Mat m(2, 3, CV_64F);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = image_from_texture(r, c);
  cv::Mat out;
  cv::warpAffine(texture, out, m, texture.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

}  // namespace expcap::tracking::testing
