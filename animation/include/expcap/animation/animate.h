// Expressions on caricatures (paper 6.2 step 3 and 6.3): an expression (an average from the
// library, or a person's own motion) played on a caricature, in the caricature's canonical
// frame, with each part's motion scaled to that part's exaggeration (motion_scaling.h), linear
// extrapolation past the apex (6.3, Fig. 10; averaging::RetargetDisplacements), optionally the
// recording's own head translation, roll and scale, and every frame kept within the caricature
// constraints.
//
// Frames: the caricature's canonical frame is its own triangle normalisation
// (normalize::TriangleCanonicalFromImage of caricature_in_image), as `expcap retarget` uses for a
// real face; results are mapped back with its inverse into the caricature's image coordinates.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "expcap/animation/motion_scaling.h"
#include "expcap/averaging/expression.h"
#include "expcap/base/progress.h"
#include "expcap/caricature/constraints.h"
#include "expcap/landmarks/shape.h"
#include "expcap/normalize/motion.h"

namespace expcap::animation {

// Head motion of a recording, relative to its neutral frame: per frame of the driving motion,
// the similarity mapping the neutral frame's image pixels to that frame's (nullopt: unknown, a
// lost frame; filled from its neighbours).
struct HeadMotion {
  // The neutral frame's normalisation: turns the image-pixel head motion into canonical units,
  // so that a face half the size moves half as far.
  landmarks::Affine2d neutral_canonical_from_image = landmarks::IdentityAffine();
  std::vector<std::optional<landmarks::Affine2d>> image_from_neutral_image;
};

// From the tracker's stabilising transforms (paper 6.1 step 2, FrameRecord::stabilized_from_image,
// fixed on the inner eye corners): frame k's head motion is inverse(stabilized_from_image_k) *
// stabilized_from_image_neutral. `neutral_index` indexes track.frames. Throws expcap::Error if
// the neutral frame was not tracked or carries no stabilising transform.
HeadMotion HeadMotionFromTrack(const landmarks::ShapeSequence& track_in_image, int neutral_index);
// From a motion's per-frame canonical_from_image (the normalisation triangle): frame k's head
// motion is inverse(canonical_from_image_k) * canonical_from_image_neutral. Throws
// expcap::Error if the neutral frame has no transform.
HeadMotion HeadMotionFromMotion(const normalize::Motion& motion);

// A person's whole recording as their own expression (6.3), frame for frame: the motion's
// displacements (gaps filled linearly, held at the ends), apex at the largest one. Throws
// expcap::Error if fewer than two frames are valid.
averaging::Expression ExpressionFromMotion(const normalize::Motion& motion, std::string name);

struct AnimateOptions {
  MotionScalingOptions scaling;
  // Linear extrapolation past the apex, as averaging::RetargetOptions::extrapolation (6.3):
  // 0 off; e continues the onset-to-apex line for e times that duration. Range [0, 10].
  double extrapolation = 0.0;
  // Frames of the output and their rate. fps 0: the expression's own rate (scaled so that
  // resampling to num_frames keeps the duration), but at least `min_fps`. fps F > 0: F frames per
  // second; with num_frames 0 the expression is resampled to F keeping its duration (21 frames of
  // an average spanning 1.6 s become 41 at 25 fps, not a 0.8 s clip). num_frames N > 0: N frames
  // (at F, or at the rate that keeps the duration).
  int num_frames = 0;
  double fps = 0.0;
  // With fps 0, an expression slower than this is resampled to it keeping the duration: an
  // average expression has few frames over its mean segment (21 over 1.6 s is 13 fps), choppy as
  // a video. 0: off (the expression's own frames, e.g. a recording shown frame for frame beside
  // its input).
  double min_fps = 0.0;
  // Gain on the recording's head translation, roll and scale (0: a still head, 1: as recorded;
  // the scale s becomes s^gain). Needs a HeadMotion with as many frames as the expression. Range
  // [0, 5].
  double head_motion = 0.0;
  // Whether the head's scale (its distance to the camera) is carried over with the head motion;
  // off: translation and roll only, the drawing keeps its size.
  bool head_scale = true;
  // Every frame kept within the caricature constraints (paper 5.1: the mouth between the nose
  // and the chin, the lips inside the jaw; 3.3: no crossing contours): a frame that breaks one
  // gets the smallest adjustment that meets them all (caricature::Adjust), a sound frame is left
  // bit for bit. Off only to study the raw motion.
  bool adjust = true;
  caricature::AdjustOptions adjust_options;
  void Check() const;  // throws expcap::Error naming the bad field
};

struct AnimationFrame {
  // The animated caricature in its canonical frame and in image coordinates.
  landmarks::Shape in_canonical;
  landmarks::Shape in_image;
  // The frame's head motion as a map of the caricature's image coordinates (identity without
  // head motion): what rigid layers drawn with the face, such as the hair, go through.
  landmarks::Affine2d head_in_image = landmarks::IdentityAffine();
  // The constraints: violations before and after the adjustment, and how far it moved a point
  // (fraction of the frame's inter-ocular distance; 0 for a sound frame).
  int violations_before = 0;
  int violations_after = 0;
  double adjustment_iod = 0.0;
  // 1, or less when no adjustment could make the frame sound at the full motion: the frame's
  // motion was then scaled towards the neutral caricature (0.75, 0.5, 0.25, 0) until one could,
  // as the caricature's own exaggeration is backed off (caricature.h). Never drawn broken.
  double motion_scale = 1.0;
};

// Over all frames of an animation.
struct AdjustmentSummary {
  int frames_violating_before = 0;  // frames with at least one violation before adjustment
  int frames_violating_after = 0;   // ... after it (0 unless even the neutral caricature fails)
  int frames_backed_off = 0;        // frames drawn with motion_scale < 1
  int violations_before = 0;        // violations, summed over frames
  int violations_after = 0;
  double max_displacement_iod = 0.0;  // largest point move of any adjustment
  // "4 of 30 frames adjusted (largest move 0.021 IOD), none left" or similar.
  std::string Describe(int frames) const;
};

struct Animation {
  std::vector<AnimationFrame> frames;
  double fps = 25.0;
  // The expression's own frame count (after extrapolation, before resampling): output frame k
  // (0-based) shows its frame OwnFrameAt(k) = k * (own_frames - 1) / (frames.size() - 1).
  int own_frames = 0;
  PartScales scales;                      // the per-part factors applied (gain included)
  landmarks::Shape caricature_in_canonical;  // the neutral caricature, its own canonical frame
  landmarks::Affine2d image_from_canonical = landmarks::IdentityAffine();  // of the caricature
  AdjustmentSummary adjustments;
  // The frames as a track in the caricature's image coordinates (every frame successful),
  // timestamps k / fps; `source` and `generator` for its metadata.
  // The expression's own (0-based, fractional) frame shown by output frame k.
  double OwnFrameAt(int k) const;
  // The output frame nearest to the expression's own frame `own` (0-based; clamped to the
  // output): how animate's --sheet-frames, which count the expression's frames, find theirs.
  int OutputFrameOf(int own) const;
  landmarks::ShapeSequence ToSequence(const std::string& source,
                                      const std::string& generator) const;
};

// Plays `expression` on the caricature `caricature_in_image` of the face `reference_in_image`
// (the face the caricature was made from; pass the same shape twice for a real, unexaggerated
// face). Frame k in the caricature's canonical frame:
//     q_k = caricature_neutral + ScaleDisplacement(d_k, scales)
// then the head motion (scaling by scale^head_motion when options.head_scale and rotation by
// head_motion * roll about the canonical origin, plus head_motion * translation), then the constraint adjustment (options.adjust), then mapped into
// the image. d_k: the expression's displacements
// after extrapolation and resampling. `head` may be null unless options.head_motion > 0.
// Throws expcap::Error on bad options, a face that cannot be normalised, or head motion whose
// frame count differs from the expression's. progress: frames done of the total.
Animation Animate(const averaging::Expression& expression,
                  const landmarks::Shape& reference_in_image,
                  const landmarks::Shape& caricature_in_image, const AnimateOptions& options,
                  const HeadMotion* head = nullptr, ProgressFn progress = {});

}  // namespace expcap::animation
