// Where an animation's frames go: a video (.mp4, .mkv, .avi, .mov through capture::VideoWriter;
// .gif through FFmpeg's gif encoder) or a folder of numbered PNG files, always written so that a
// failure leaves earlier results in place.
#pragma once

#include <filesystem>
#include <functional>

#include <opencv2/core.hpp>

#include "expcap/base/progress.h"

namespace expcap::animation {

enum class FrameOutputKind { kVideo, kFolder };

// A folder when `path` ends with a separator or is an existing folder; a video when its
// extension is .mp4, .mkv, .avi, .mov or .gif (any case). Throws expcap::Error otherwise.
FrameOutputKind FrameOutputKindOf(const std::filesystem::path& path);

// Renders frame k (0-based) as an 8-bit BGR image; every frame the same size.
using FrameRenderer = std::function<cv::Mat(int k)>;

// Writes frames 0..count-1 to `path` at `fps` frames per second. A video goes to a temporary
// file renamed into place at the end; a folder (created if missing) gets frame_00001.png... each
// written atomically, and numbered frames of an earlier, longer run beyond `count` are removed
// once all new ones are in place. Throws expcap::Error; progress: frames written of count.
void WriteFrames(const FrameRenderer& render, int count, double fps,
                 const std::filesystem::path& path, ProgressFn progress = {});

// The name of frame k (0-based) in a folder output: "frame_00001.png" for k = 0.
std::string FrameFileName(int k);

}  // namespace expcap::animation
