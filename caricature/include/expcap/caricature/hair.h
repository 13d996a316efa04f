// Hair for caricatures (paper 3.3, Fig. 2f): extracted from the input photograph as a binary mask
// and warped with the face contour onto the caricature, where viz draws it filled under the lines.
//
// Extraction: hair is the non-skin region around the head, connected to it. The image is resampled
// into a face-aligned work raster (the outer eye corners fix position, rotation and scale), the
// person's own skin colour is learned inside the face outline (capture's colour segmentation,
// paper 6.1 step 1) and gives the skin's median brightness; hair candidates are the pixels of the
// head region (an ellipse around the face, outside the face outline closed over the brows) darker
// than the skin by `dark_fraction` (brown hair has skin's chroma, so darkness, not the skin
// classifier, decides); optionally GrabCut separates hair from the background by colour instead
// (`colour_model`). Components touching the upper rim of the face are kept, cleaned
// morphologically. Not separable: light hair (default rule), a background as dark as the hair next
// to the head, hair of the skin's own colour and brightness.
//
// Warp: a thin-plate spline (Bookstein 1989) driven by the jaw and brow points of the input face
// and of the caricature, evaluated backwards (caricature -> input) on a coarse grid and
// interpolated; it reproduces any affine change exactly and bends smoothly with the contour.
#pragma once

#include <opencv2/core.hpp>

#include "expcap/capture/skin_segmentation.h"
#include "expcap/landmarks/shape.h"
#include "expcap/viz/face_drawing.h"

namespace expcap::caricature {

// A hair mask and the affine map from its pixels into the frame of the face it belongs to
// (`shape_from_mask`): image pixels for an extracted layer, the caricature's frame after WarpHair.
// viz::FaceDrawingExtras::hair takes it as is.
using HairLayer = viz::MaskLayer;

struct HairOptions {
  // Work raster resolution: pixels per inter-ocular distance (outer eye corners). 64 keeps a
  // 512 x 512 portrait's hair at about its own resolution and the work cheap.
  double work_iod_px = 64;
  // Head region, in IOD from the eye midpoint (x along the eyes, y down): an ellipse centred
  // `head_centre_y` below the eyes (negative: above) with half-width = half the jaw width +
  // `side_margin` and half-height `head_half_height`; hair is searched inside it.
  double head_centre_y = -0.1;
  double side_margin = 0.8;
  double head_half_height = 2.0;
  // The face outline (jaw closed over the brows) is lifted by this above the brows (IOD), so brows
  // never count as hair.
  double brow_clearance = 0.08;
  // Hair is darker than skin: luma below dark_fraction x the median skin luma inside the face.
  double dark_fraction = 0.72;
  // Morphological clean-up radii (IOD): opening removes specks, closing fills gaps between strands.
  double open_radius = 0.03;
  double close_radius = 0.06;
  // Components touching the rim of the face above `rim_below_eyes` IOD below the eye line (the
  // upper part of the face contour: temples, forehead) are hair; the rim band is `rim_width` wide.
  double rim_below_eyes = 0.4;
  double rim_width = 0.25;
  // Off (default): darkness decides (paper 3.3: the dark region around the head); on real frames
  // (lp_d0, lp_d9, cap12) this is the reliable rule, ~0.1 s. On: GrabCut separates hair from the
  // background by colour (mixtures learned from the head region against the background around
  // it), which also finds light hair on a background of another colour but is 10-50x slower and
  // took walls and shadows for hair on those real frames.
  bool colour_model = false;
  int colour_iterations = 4;
  // With the colour model, skin-coloured pixels whose luma differs from the skin's median by more
  // than this fraction are hair candidates too (brown and blond hair share skin's chroma).
  double skin_luma_tolerance = 0.25;
  // Components smaller than this area (IOD^2) are dropped.
  double min_area = 0.02;
  capture::SkinModelOptions skin{};
  void Check() const;  // throws Error naming the offending field
};

// The hair of the face `face_in_image` (59 points, image pixels of image_bgr; the jaw, brows and
// outer eye corners must be finite) in the 8-bit BGR photograph. The mask (255 = hair) is the work
// raster; shape_from_mask maps it into image pixels. No hair found: an all-zero mask, not an
// error. Throws Error for a bad image, missing points or an IOD under 8 pixels.
HairLayer ExtractHair(const cv::Mat& image_bgr, const landmarks::Shape& face_in_image,
                      const HairOptions& options = {});

struct HairWarpOptions {
  // Thin-plate spline smoothing (lambda added to the kernel's diagonal, in the spline's normalised
  // frame where the control points have unit RMS radius); 0 interpolates exactly.
  double regularization = 0.0;
  // The backward map is evaluated exactly every `grid_step` output pixels and bilinearly in between.
  int grid_step = 4;
  void Check() const;
};

// The hair carried from `from_face` (in the frame of hair.shape_from_mask, e.g. the input image)
// to `to_face` (the caricature, any frame): jaw and brow points drive a thin-plate spline. The
// result's mask has the source's resolution relative to the face size; its shape_from_mask maps
// into to_face's frame. Throws Error when a jaw or brow point is not finite or the control points
// are degenerate (coincident, collinear).
HairLayer WarpHair(const HairLayer& hair, const landmarks::Shape& from_face,
                   const landmarks::Shape& to_face, const HairWarpOptions& options = {});

}  // namespace expcap::caricature
