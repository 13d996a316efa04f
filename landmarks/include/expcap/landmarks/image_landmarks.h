// The still-image landmarks CSV of `expcap landmarks` (and of `expcap caricature --csv` in batch):
// header `image,success,x_0..x_58,y_0..y_58`, one row an image, pixels of that image. The image
// field is RFC 4180 quoted when it holds a comma, quote or line break. A success=0 row has empty
// coordinates. The reader is strict like the others (formats.h): errors name file, line, field.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "expcap/landmarks/shape.h"

namespace expcap::landmarks {

struct ImageLandmarks {
  std::string image;   // as written in the file (path of the image)
  bool success = false;
  Shape shape;         // 59 finite points when success, NaN otherwise
};

std::vector<ImageLandmarks> ReadLandmarksCsv(const std::filesystem::path& path);
// Atomic; a success row must have 59 finite points.
void WriteLandmarksCsv(const std::vector<ImageLandmarks>& rows, const std::filesystem::path& path);

// Whether the first line of a .csv file is a landmarks CSV header (starts with "image,").
bool IsLandmarksCsv(const std::filesystem::path& path);

}  // namespace expcap::landmarks
