// Still images read and encoded through OpenCV's imgcodecs, loaded on first use (dlopen) rather
// than linked: imgcodecs brings GDAL, GDCM, OpenEXR, poppler and their dependencies, 76 of the
// 251 shared libraries `expcap` used to load at every start and ~75 % of its ~0.13 s start-up CPU
// (ld.so's symbol lookups: 163000 relocations, 48000 of them GDAL's; GDCM's static
// dictionaries), paid by every `expcap track` of a video that never reads an image (issue 7).
// The same functions as cv::imread / cv::imencode (the same decoders, EXIF orientation, flags).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>  // the flag enums only (IMREAD_*, IMWRITE_*); nothing linked

namespace expcap::capture {

// cv::imread(path, flags): an empty Mat when the file is missing or not a decodable image.
// Throws expcap::Error (one line) only when OpenCV's imgcodecs library cannot be loaded.
cv::Mat ReadImage(const std::filesystem::path& path, int flags = cv::IMREAD_COLOR);

// cv::imencode(ext, image, bytes, params): false when OpenCV cannot encode it. `ext` as ".png".
// Throws expcap::Error (one line) only when OpenCV's imgcodecs library cannot be loaded.
bool EncodeImage(const std::string& ext, const cv::Mat& image, std::vector<uint8_t>& bytes,
                 const std::vector<int>& params = {});

}  // namespace expcap::capture
