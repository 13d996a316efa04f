// Putting an expression onto another person's face (paper 6.2 step 3 "applied to the other
// facial caricature", 6.3): the displacements are applied in the canonical frame of the target
// face, whose triangle normalisation sets their scale and orientation, and mapped back into the
// target's image coordinates.
#pragma once

#include <vector>

#include "expcap/averaging/expression.h"
#include "expcap/landmarks/shape.h"

namespace expcap::averaging {

struct RetargetOptions {
  // Gain G applied to every displacement (1: as recorded; >1 exaggerates, as 6.3's "motion
  // parameters are also exaggerated"). Any finite value >= 0.
  double gain = 1.0;
  // Frames of the output; 0 keeps the expression's own count (after any extrapolation).
  int num_frames = 0;
  // Linear extrapolation along the time axis beyond the apex (6.3): 0 is off; e > 0 drops the
  // frames after the apex and continues the straight line from frame 0 to the apex for a further
  // e times the onset-to-apex duration, so the last frame shows (1 + e) times the apex
  // displacement of the linear trend.
  double extrapolation = 0.0;
  // Frames per second of the output timestamps; 0 uses the expression's fps (scaled so the
  // duration is kept when num_frames resamples).
  double fps = 0.0;
  void Check() const;
};

// The expression on the face `neutral_in_image` (59 finite points, image pixels): frame k is
// image_from_canonical(canonical neutral of the target + gain * displacement_k). Returns a
// sequence in image coordinates (metadata coordinate_frame "image", every frame successful).
// Throws expcap::Error on bad options, an invalid expression or a face that cannot be
// normalised.
landmarks::ShapeSequence Retarget(const Expression& expression,
                                  const landmarks::Shape& neutral_in_image,
                                  const RetargetOptions& options);

// The displacement track after options.extrapolation and options.num_frames, canonical units
// (what Retarget applies, before the gain).
std::vector<landmarks::Shape> RetargetDisplacements(const Expression& expression,
                                                    const RetargetOptions& options);

// Frames of the expression after options.extrapolation, before options.num_frames resamples
// them: output frame j of RetargetDisplacements shows time j * (own - 1) / (frames - 1) of it.
int RetargetOwnFrames(const Expression& expression, const RetargetOptions& options);
// Frames per second of what Retarget returns: options.fps, else the expression's, scaled so
// that resampling keeps the duration.
double RetargetFps(const Expression& expression, const RetargetOptions& options);

}  // namespace expcap::averaging
