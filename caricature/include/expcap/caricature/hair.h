// Hair for caricatures (paper 3.3, Fig. 2f): extracted from the input photograph as a binary mask
// and warped with the face contour onto the caricature, where viz draws it filled under the lines.
//
// Extraction: hair is what is around the head, connected to it, and neither background nor skin.
// The image is resampled into a face-aligned work raster (the outer eye corners fix position,
// rotation and scale). The default rule (kRegions) models three colour classes in CIE Lab: the
// background from the photograph's border (top and sides, inside any black bars, outside the head
// region), grown inwards through the head region's pixels of its shades away from the face (a wall
// shaded towards the head is still background); the skin from the face (capture's colour
// segmentation inside the face outline, paper 6.1 step 1) and the forehead below the hairline; the
// hair from what is far from both at the hairline (found going up from the brows: the first edge
// into a colour far from the skin) and over the brows, then beside the temples where it resembles
// that. Every pixel of the head region takes the nearest class. So dark hair on a dark background,
// light hair on a light one and brown hair of skin's chroma are told apart by colour and
// brightness together, not by darkness alone (on real recordings: tests/caricature/hair_real_test.cc,
// hand-labelled points on seven clips). The older rules stay options: kDark (darker than the skin
// by `dark_fraction`: the paper's "dark region around the head", takes a dark background for
// hair) and kGrabCut (colour mixtures of hair against the background around the head, slower).
// Components touching the upper rim of the face (or kRegions' hairline) are kept, cleaned
// morphologically. Not separable by any of them: hair of the background's own colour right next
// to the head (black hair before a dark room), hair of the skin's own colour and brightness.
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

enum class HairRule {
  kRegions,  // background / skin / hair colour classes, nearest class (default)
  kDark,     // darker than the skin
  kGrabCut,  // GrabCut colour mixtures of hair against the background around the head
};

struct HairOptions {
  HairRule rule = HairRule::kRegions;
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
  // upper part of the face contour: temples, forehead), or kRegions' hairline band, are hair; the
  // rim band is `rim_width` wide.
  double rim_below_eyes = 0.4;
  double rim_width = 0.25;
  // kRegions: the background is sampled in a band `border_band` (fraction of the picture's smaller
  // side) along the top and the sides of the photograph, outside the head region grown by
  // `border_head_clearance`; with fewer than `min_background_samples` such pixels (a close-up
  // whose head fills the frame) the kDark rule is used instead. Colours are compared in Lab with
  // the lightness weighted by `lightness_weight`, after a
  // blur of `smooth_radius` IOD (strands, noise). A pixel is a hair seed when it is at
  // least `seed_distance` (Lab units) from the background and the skin clusters; seeds within the
  // rim band (below) train the hair clusters; with fewer than `min_hair_seeds` (IOD^2 area) no
  // hair is found. The defaults were chosen on 20 generated people on their own backgrounds
  // (hair_test: median IoU 0.91, every one above 0.84 with them; a lightness weight of 0.5 or no
  // texture left brown hair on brown skin unfound).
  double border_band = 0.04;
  double border_head_clearance = 1.15;
  int min_background_samples = 200;
  double lightness_weight = 1.0;
  double smooth_radius = 0.025;
  // Texture: the local RMS (within `texture_radius` IOD) of L's fine detail (L minus its blur at
  // `fine_radius` IOD), times `texture_weight`, is a fourth feature: strands make hair rougher
  // than skin of its colour, and unlike L's local spread it does not mark the hairline's edge.
  double texture_radius = 0.04;
  double fine_radius = 0.015;
  double texture_weight = 6.0;
  double seed_distance = 12;
  // kRegions, the hairline (see RegionsHair in hair.cc): going up each column over the brows from
  // the face outline, the first pixel far from the skin that differs from the pixel
  // `hairline_step` IOD below by more than seed_distance, searched up to `hairline_reach` IOD
  // above the outline; hair seeds are taken in the `hairline_band` IOD above it.
  double hairline_step = 0.06;
  double hairline_band = 0.2;
  double hairline_reach = 1.5;
  // kRegions: the background model grows inwards through the head region's pixels at least this
  // far from the face outline (IOD) that are within seed_distance of it (see RegionsHair).
  double background_clearance = 0.6;
  double min_hair_seeds = 0.03;
  int colour_iterations = 4;  // kGrabCut
  // kGrabCut: skin-coloured pixels whose luma differs from the skin's median by more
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
