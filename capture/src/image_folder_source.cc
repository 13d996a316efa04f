#include "expcap/capture/image_folder_source.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <system_error>

#include "expcap/base/error.h"
#include "expcap/capture/image_io.h"
#include "expcap/capture/video_reader.h"

namespace expcap::capture {
namespace {

bool IsImageFile(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
         ext == ".tiff";
}

}  // namespace

void ImageFolderOptions::Check() const {
  Require(std::isfinite(fps) && fps > 0,
          "image folder: fps must be a positive number, got " + std::to_string(fps));
}

ImageFolderSource::ImageFolderSource(const std::filesystem::path& folder,
                                     const ImageFolderOptions& options)
    : options_(options) {
  options_.Check();
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    throw Error("cannot read image folder " + folder.string() + ": not a folder");
  }
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (entry.is_regular_file() && IsImageFile(entry.path())) files_.push_back(entry.path());
  }
  if (ec) throw Error("cannot read image folder " + folder.string() + ": " + ec.message());
  if (files_.empty()) {
    throw Error("cannot read image folder " + folder.string() +
                ": it holds no .png/.jpg/.bmp/.tif image");
  }
  // Lexicographic order of the file names: frame_0001.png < frame_0002.png (zero-padded names
  // are the convention of ffmpeg's image2 muxer and of annotation datasets).
  std::sort(files_.begin(), files_.end());

  // Size and format from the first image; every later image must match it (checked in Read).
  const cv::Mat first = ReadImage(files_.front(), cv::IMREAD_COLOR);
  if (first.empty())
    throw Error("cannot read image " + files_.front().string() + ": not a readable image");
  info_.path = folder.string();
  info_.width = first.cols;
  info_.height = first.rows;
  info_.fps = options_.fps;
  info_.frame_count = static_cast<int64_t>(files_.size());
  info_.duration_s = static_cast<double>(files_.size()) / options_.fps;
  info_.codec = "image";
  info_.pixel_format = "bgr24";
}

bool ImageFolderSource::Read(Frame* frame) {
  if (frame == nullptr) throw std::logic_error("ImageFolderSource::Read: null frame");
  if (next_ >= files_.size()) return false;
  // Consumed even when unreadable: a caller that catches the Error moves on to the next image.
  const size_t index = next_++;
  const auto& file = files_[index];
  cv::Mat bgr = ReadImage(file, cv::IMREAD_COLOR);
  if (bgr.empty()) throw Error("cannot read image " + file.string() + ": not a readable image");
  if (bgr.cols != info_.width || bgr.rows != info_.height) {
    throw Error("image " + file.string() + " is " + std::to_string(bgr.cols) + "x" +
                std::to_string(bgr.rows) + ", but the folder's first image is " +
                std::to_string(info_.width) + "x" + std::to_string(info_.height));
  }
  frame->bgr = std::move(bgr);
  frame->index = static_cast<int64_t>(index);
  frame->timestamp_s = static_cast<double>(index) / options_.fps;
  return true;
}

std::unique_ptr<FrameSource> OpenFrameSource(const std::filesystem::path& path,
                                             const VideoReaderOptions& video) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return std::make_unique<ImageFolderSource>(path);
  return VideoReader::Open(path, video);
}

}  // namespace expcap::capture
