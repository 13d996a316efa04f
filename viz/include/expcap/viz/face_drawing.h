// Line drawings of a 59-point face (paper Fig. 2): each part a smooth curve through its points
// (centripetal Catmull-Rom turned into cubic Beziers; closed for the eyes and mouth with sharp
// corners where the lids and lips meet, open for the brows, jaw and nose), strokes whose width
// scales with the face (its inter-ocular distance), fitted to the page with a margin. The same
// Cairo code path writes SVG (vector, one <path> per part, for artists to edit), PDF, and PNG at
// any size, and renders BGR frames for videos. Optional layers: hair (a binary mask drawn filled
// under the lines, paper 3.3 / Fig. 2f) and the input photograph side by side.
//
// Frames: a Shape is in its own frame (image pixels, the canonical frame, ...); the drawing maps it
// onto the page by `page_from_shape`, a similarity (uniform scale, no rotation) in page units
// (pixels of the PNG; SVG/PDF user units, one per pixel). Animations fix that transform once
// (FitPageFromShape on a reference shape) so the face does not jitter from frame to frame.
//
// Thread-safety: free functions without shared state; safe to call from several threads.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "expcap/landmarks/shape.h"
#include "expcap/viz/line_plot.h"

namespace expcap::viz {

struct FaceDrawingOptions {
  // Page of the drawing (without a side image), page units (= pixels of a PNG).
  int width_px = 512;
  int height_px = 512;
  // Free border around the fitted face (shape plus hair), as a fraction of the page's smaller side.
  double margin = 0.08;
  // Stroke width = stroke_scale * 0.025 * the face's IOD on the page (about 6 px for a face filling
  // a 512 px page); the nose bridge is drawn at 60 % of it.
  double stroke_scale = 1.0;
  Colour line_colour{0, 0, 0};
  Colour background{255, 255, 255};
  Colour hair_colour{0, 0, 0};
  // Sharp corners where upper and lower lid / lip meet (two curves per closed part instead of one
  // smooth loop that rounds the corners off).
  bool sharp_corners = true;
  bool nose_bridge = true;  // the line from the top of the bridge to the tip (points 27-29)
  bool show_points = false;  // a dot at each of the 59 points, e.g. for checking a fit
  Colour point_colour{213, 94, 0};
  void Check() const;  // throws Error for a page under 16 px or over 16384 px, margin outside
                       // [0, 0.45), non-positive stroke scale
};

// A binary mask layer (hair) and where it sits: `shape_from_mask` maps mask pixel coordinates
// (x right, y down, pixel centres at integers) into the drawn shape's frame (an affine map).
struct MaskLayer {
  cv::Mat mask;  // CV_8U; > 127 is inside
  landmarks::Affine2d shape_from_mask = landmarks::IdentityAffine();
  void Check() const;  // throws Error for an empty or non-8-bit single-channel mask
};

struct FaceDrawingExtras {
  std::optional<MaskLayer> hair;  // filled in hair_colour under the lines
  // Shown left of the drawing, scaled to the page height (keeping its aspect ratio); the page
  // grows by the image's width. Drawn as is (8-bit BGR).
  std::optional<cv::Mat> side_image_bgr;
  // Fixed transform shape -> drawing page (before the side image is put to its left); default:
  // FitPageFromShape(shape, options, hair).
  std::optional<landmarks::Affine2d> page_from_shape;
};

// The similarity that fits the bounding box of the finite points of `reference` (and of the hair
// mask's inside, when given) centred into the page with the margin. Throws Error when the
// reference has fewer than two finite points or no extent.
landmarks::Affine2d FitPageFromShape(const landmarks::Shape& reference,
                                     const FaceDrawingOptions& options,
                                     const std::optional<MaskLayer>& hair = std::nullopt);

// Writes the drawing as .svg, .pdf or .png (by extension, case-insensitive) atomically. Parts with
// a non-finite point are drawn only along their runs of finite points. Throws Error for another
// extension, bad options or a shape without two finite points.
void WriteFaceDrawing(const landmarks::Shape& shape, const FaceDrawingOptions& options,
                      const std::filesystem::path& path, const FaceDrawingExtras& extras = {});

// The same drawing as an 8-bit BGR frame of (side image width +) width_px x height_px.
cv::Mat RenderFaceDrawing(const landmarks::Shape& shape, const FaceDrawingOptions& options,
                          const FaceDrawingExtras& extras = {});

struct ContactSheetOptions {
  int columns = 4;          // frames per row (fewer if there are fewer frames)
  int cell_width_px = 256;  // each frame is scaled to this width, keeping its aspect ratio
  double label_px = 14;     // cap height of the labels under the frames, page units
  int gap_px = 12;          // space between cells and around the sheet
  std::string title{};      // above the grid, if not empty
  Colour background{255, 255, 255};
  void Check() const;       // throws Error for columns < 1, a cell under 16 px, a bad label size
};

// A grid of frames (8-bit BGR or grey, any sizes; each scaled to the cell width) with a label under
// each, as .png, .svg or .pdf by extension, written atomically. `labels` is empty or one per frame.
void WriteContactSheet(const std::vector<cv::Mat>& frames, const std::vector<std::string>& labels,
                       const std::filesystem::path& path, const ContactSheetOptions& options = {});
// The same sheet as an 8-bit BGR image.
cv::Mat RenderContactSheet(const std::vector<cv::Mat>& frames,
                           const std::vector<std::string>& labels,
                           const ContactSheetOptions& options = {});

}  // namespace expcap::viz
