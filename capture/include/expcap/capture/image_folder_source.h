// Frames from a folder of images (png, jpg, bmp, tif), in lexicographic file-name order.
#pragma once

#include <filesystem>
#include <memory>
#include <vector>

#include "expcap/capture/frame_source.h"
#include "expcap/capture/video_reader.h"

namespace expcap::capture {

struct ImageFolderOptions {
  double fps = 25.0;  // the folder carries no time; timestamps are index / fps
  void Check() const;
};

class ImageFolderSource : public FrameSource {
 public:
  // Throws expcap::Error if the folder is missing or holds no image.
  ImageFolderSource(const std::filesystem::path& folder, const ImageFolderOptions& options = {});
  bool Read(Frame* frame) override;  // Throws on an unreadable image, naming it.
  const SourceInfo& info() const override { return info_; }
  const std::vector<std::filesystem::path>& files() const { return files_; }

 private:
  std::vector<std::filesystem::path> files_;
  ImageFolderOptions options_;
  SourceInfo info_;
  size_t next_ = 0;
};

// Opens a video file (VideoReader) or, for a directory, an image folder (ImageFolderSource, 25 fps)
// behind the FrameSource interface. Throws expcap::Error naming the path. `video` applies to a
// video file only (autorotation, decoder threads).
std::unique_ptr<FrameSource> OpenFrameSource(const std::filesystem::path& path,
                                             const VideoReaderOptions& video = {});

}  // namespace expcap::capture
