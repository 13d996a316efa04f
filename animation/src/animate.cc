#include "expcap/animation/animate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include <Eigen/LU>

#include "expcap/averaging/average.h"
#include "expcap/averaging/retarget.h"
#include "expcap/base/error.h"
#include "expcap/normalize/canonical.h"
#include "expcap/normalize/segments.h"

namespace expcap::animation {

using landmarks::Affine2d;
using landmarks::Shape;

void AnimateOptions::Check() const {
  scaling.Check();
  averaging::RetargetOptions r;
  r.extrapolation = extrapolation;
  r.num_frames = num_frames;
  r.fps = fps;
  r.Check();
  Require(std::isfinite(min_fps) && min_fps >= 0 && min_fps <= 1000,
          "animate options: min_fps must be in [0, 1000], got " + std::to_string(min_fps));
  Require(std::isfinite(head_motion) && head_motion >= 0 && head_motion <= 5,
          "animate options: head_motion must be in [0, 5], got " + std::to_string(head_motion));
  adjust_options.Check();
}

std::string AdjustmentSummary::Describe(int frames) const {
  char text[200];
  if (frames_violating_before == 0) {
    std::snprintf(text, sizeof(text), "no frame of %d needed adjusting", frames);
  } else {
    std::snprintf(text, sizeof(text), "%d of %d frames adjusted (largest move %.3f IOD, %d with the motion backed off), %s",
                  frames_violating_before, frames, max_displacement_iod, frames_backed_off,
                  frames_violating_after == 0
                      ? "none left"
                      : (std::to_string(frames_violating_after) + " still violating").c_str());
  }
  return text;
}

HeadMotion HeadMotionFromTrack(const landmarks::ShapeSequence& track, int neutral_index) {
  Require(neutral_index >= 0 && neutral_index < static_cast<int>(track.frames.size()),
          "head motion: neutral frame " + std::to_string(neutral_index) + " is not in the track");
  const landmarks::FrameRecord& n = track.frames[static_cast<size_t>(neutral_index)];
  Require(n.success && n.stabilized_from_image.has_value(),
          "head motion: the neutral frame (frame " + std::to_string(n.frame_index) +
              ") has no stabilising transform (track it with `expcap track`, JSON output)");
  HeadMotion out;
  out.neutral_canonical_from_image = normalize::TriangleCanonicalFromImage(n.shape);
  for (const landmarks::FrameRecord& f : track.frames) {
    if (f.success && f.stabilized_from_image.has_value() && f.stabilized_from_image->allFinite()) {
      // neutral image -> stabilised (first-frame) coordinates -> this frame's image.
      out.image_from_neutral_image.push_back(landmarks::Compose(
          landmarks::Inverse(*f.stabilized_from_image), *n.stabilized_from_image));
    } else {
      out.image_from_neutral_image.push_back(std::nullopt);
    }
  }
  return out;
}

HeadMotion HeadMotionFromMotion(const normalize::Motion& motion) {
  Require(motion.neutral_index >= 0 && motion.neutral_index < motion.num_frames(),
          "head motion: the motion's neutral index is out of range");
  const Affine2d& c_n = motion.frames[static_cast<size_t>(motion.neutral_index)].canonical_from_image;
  Require(c_n.allFinite(), "head motion: the motion's neutral frame has no canonical_from_image");
  HeadMotion out;
  out.neutral_canonical_from_image = c_n;
  for (const normalize::MotionFrame& f : motion.frames) {
    if (f.valid && f.canonical_from_image.allFinite()) {
      out.image_from_neutral_image.push_back(
          landmarks::Compose(landmarks::Inverse(f.canonical_from_image), c_n));
    } else {
      out.image_from_neutral_image.push_back(std::nullopt);
    }
  }
  return out;
}

averaging::Expression ExpressionFromMotion(const normalize::Motion& motion, std::string name) {
  averaging::ExpressionSample sample;
  sample.motion = motion;
  sample.segment = normalize::SegmentFromRange(motion, 0, motion.num_frames() - 1);
  averaging::AverageOptions o;
  o.alignment = averaging::TimeAlignment::kNone;  // frame for frame
  return averaging::PersonalExpression(sample, name, o);
}

namespace {

// In-plane head pose of one frame relative to the neutral, in the source's canonical frame: a
// scaling by exp(log_scale) and a rotation by `roll` (radians) about the canonical origin, then a
// translation. The scale is kept as its logarithm so that interpolation and the gain act on it
// as on the roll (gain g: the scale to the power g).
struct Pose {
  double roll = 0.0;
  double log_scale = 0.0;
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
};

// Per source frame; unknown frames interpolated linearly between known ones (held at the ends);
// the roll unwrapped so interpolation never jumps across +-pi.
std::vector<Pose> SourcePoses(const HeadMotion& head) {
  const Affine2d image_from_canonical = landmarks::Inverse(head.neutral_canonical_from_image);
  const size_t n = head.image_from_neutral_image.size();
  std::vector<std::optional<Pose>> known(n);
  double previous_roll = 0.0;
  for (size_t k = 0; k < n; ++k) {
    if (!head.image_from_neutral_image[k].has_value()) continue;
    // The head motion conjugated into canonical coordinates: canonical -> neutral image ->
    // frame image -> (neutral's) canonical.
    const Affine2d h = landmarks::Compose(
        head.neutral_canonical_from_image,
        landmarks::Compose(*head.image_from_neutral_image[k], image_from_canonical));
    double roll = std::atan2(h(1, 0), h(0, 0));
    roll += 2 * std::numbers::pi * std::round((previous_roll - roll) / (2 * std::numbers::pi));
    previous_roll = roll;
    const double det = h.leftCols<2>().determinant();
    Require(std::isfinite(det) && det > 0, "head motion: a frame's transform is not a similarity");
    known[k] = Pose{roll, 0.5 * std::log(det), h.col(2)};
  }
  std::vector<Pose> out(n);
  int last = -1;
  for (int k = 0; k < static_cast<int>(n); ++k) {
    if (known[static_cast<size_t>(k)]) {
      out[static_cast<size_t>(k)] = *known[static_cast<size_t>(k)];
      last = k;
      continue;
    }
    int next = k + 1;
    while (next < static_cast<int>(n) && !known[static_cast<size_t>(next)]) ++next;
    if (last < 0 && next >= static_cast<int>(n)) continue;  // nothing known: still head
    if (last < 0) {
      out[static_cast<size_t>(k)] = *known[static_cast<size_t>(next)];
    } else if (next >= static_cast<int>(n)) {
      out[static_cast<size_t>(k)] = *known[static_cast<size_t>(last)];
    } else {
      const double w = static_cast<double>(k - last) / (next - last);
      const Pose& a = *known[static_cast<size_t>(last)];
      const Pose& b = *known[static_cast<size_t>(next)];
      out[static_cast<size_t>(k)] = {(1 - w) * a.roll + w * b.roll, (1 - w) * a.log_scale + w * b.log_scale,
                                     (1 - w) * a.translation + w * b.translation};
    }
  }
  return out;
}

Pose PoseAt(const std::vector<Pose>& poses, double u) {
  const int n = static_cast<int>(poses.size());
  if (n == 1) return poses[0];
  const int i = std::clamp(static_cast<int>(std::floor(u)), 0, n - 2);
  const double w = std::clamp(u - i, 0.0, 1.0);
  const Pose& a = poses[static_cast<size_t>(i)];
  const Pose& b = poses[static_cast<size_t>(i + 1)];
  return {(1 - w) * a.roll + w * b.roll, (1 - w) * a.log_scale + w * b.log_scale,
          (1 - w) * a.translation + w * b.translation};
}

// The pose times `gain` as a map of canonical coordinates (the scale left at 1 unless `scale`).
Affine2d PoseTransform(const Pose& pose, double gain, bool scale) {
  const double a = gain * pose.roll;
  const double s = scale ? std::exp(gain * pose.log_scale) : 1.0;
  Affine2d t;
  t << s * std::cos(a), -s * std::sin(a), gain * pose.translation.x(), s * std::sin(a),
      s * std::cos(a), gain * pose.translation.y();
  return t;
}

// Output frame k of `total` shows the expression's own frame k * (own - 1) / (total - 1): the
// own frames spread evenly over the output, first and last kept.
double OwnFrameOf(int k, int own, int total) {
  return total > 1 ? static_cast<double>(k) * (own - 1) / (total - 1) : 0.0;
}

}  // namespace

double Animation::OwnFrameAt(int k) const {
  return OwnFrameOf(k, own_frames, static_cast<int>(frames.size()));
}

int Animation::OutputFrameOf(int own) const {
  const int total = static_cast<int>(frames.size());
  if (total == 0) return 0;
  own = std::clamp(own, 0, std::max(0, own_frames - 1));
  if (own_frames <= 1 || total <= 1) return std::min(own, total - 1);
  return static_cast<int>(std::lround(static_cast<double>(own) * (total - 1) / (own_frames - 1)));
}

landmarks::ShapeSequence Animation::ToSequence(const std::string& source,
                                               const std::string& generator) const {
  landmarks::ShapeSequence seq;
  seq.meta.source = source;
  seq.meta.fps = fps;
  seq.meta.coordinate_frame = "image";
  seq.meta.generator = generator;
  for (size_t k = 0; k < frames.size(); ++k) {
    landmarks::FrameRecord f;
    f.frame_index = static_cast<int64_t>(k);
    f.timestamp_s = static_cast<double>(k) / fps;
    f.success = true;
    f.confidence = 1.0;
    f.shape = frames[k].in_image;
    seq.frames.push_back(std::move(f));
  }
  return seq;
}

Animation Animate(const averaging::Expression& expression, const Shape& reference_in_image,
                  const Shape& caricature_in_image, const AnimateOptions& options,
                  const HeadMotion* head, ProgressFn progress) {
  options.Check();
  Require(reference_in_image.AllFinite(), "animate: the reference face has non-finite points");
  Require(caricature_in_image.AllFinite(), "animate: the caricature has non-finite points");
  averaging::RetargetOptions r;
  r.extrapolation = options.extrapolation;
  r.num_frames = options.num_frames;
  r.fps = options.fps;
  {
    // A rate asked for (or the floor min_fps) without a frame count: resampled so the duration
    // stays the expression's.
    averaging::RetargetOptions own = r;
    own.num_frames = 0;
    own.fps = 0;
    const double own_fps = averaging::RetargetFps(expression, own);
    const int own_frames = averaging::RetargetOwnFrames(expression, own);
    double target = options.fps;
    if (target == 0 && options.min_fps > 0 && own_fps < options.min_fps) target = options.min_fps;
    if (target > 0 && options.num_frames == 0 && own_frames > 1 && std::abs(target - own_fps) > 1e-9) {
      const double duration_s = (own_frames - 1) / own_fps;
      r.num_frames = std::clamp(static_cast<int>(std::lround(duration_s * target)) + 1, 2,
                                averaging::kMaxAverageFrames);
      r.fps = target;
    } else if (target > 0) {
      r.fps = target;
    }
  }
  const std::vector<Shape> track = averaging::RetargetDisplacements(expression, r);

  std::vector<Pose> poses;
  if (options.head_motion > 0) {
    Require(head != nullptr, "animate: head motion asked for, but the motion carries none");
    Require(static_cast<int>(head->image_from_neutral_image.size()) == expression.num_frames(),
            "animate: head motion has " + std::to_string(head->image_from_neutral_image.size()) +
                " frames, the expression " + std::to_string(expression.num_frames()));
    poses = SourcePoses(*head);
  }

  Animation out;
  Affine2d caricature_canonical_from_image, reference_canonical_from_image;
  try {
    caricature_canonical_from_image = normalize::TriangleCanonicalFromImage(caricature_in_image);
    reference_canonical_from_image = normalize::TriangleCanonicalFromImage(reference_in_image);
  } catch (const Error& e) {
    throw Error(std::string("animate: a face cannot be normalised: ") + e.what());
  }
  out.image_from_canonical = landmarks::Inverse(caricature_canonical_from_image);
  out.caricature_in_canonical = landmarks::Apply(caricature_canonical_from_image, caricature_in_image);
  out.scales = ComputePartScales(landmarks::Apply(reference_canonical_from_image, reference_in_image),
                                 out.caricature_in_canonical, options.scaling);
  out.fps = averaging::RetargetFps(expression, r);

  // Output frame j shows time u_j of the extrapolated track (before resampling); past the apex
  // the head holds its apex pose, as the extrapolated frames have no recording behind them.
  const int own = averaging::RetargetOwnFrames(expression, r);
  out.own_frames = own;
  const int total = static_cast<int>(track.size());
  out.frames.reserve(track.size());
  for (int j = 0; j < total; ++j) {
    AnimationFrame f;
    const landmarks::Shape motion = ScaleDisplacement(track[static_cast<size_t>(j)], out.scales);
    Affine2d pose = landmarks::IdentityAffine();
    if (!poses.empty()) {
      double u = OwnFrameOf(j, own, total);
      if (options.extrapolation > 0) u = std::min(u, static_cast<double>(expression.apex_index));
      pose = PoseTransform(PoseAt(poses, u), options.head_motion, options.head_scale);
      f.head_in_image = landmarks::Compose(
          out.image_from_canonical, landmarks::Compose(pose, caricature_canonical_from_image));
    }
    const auto frame_at = [&](double t) {
      return landmarks::Apply(pose, out.caricature_in_canonical + motion * t);
    };
    f.in_canonical = frame_at(1.0);
    if (options.adjust) {
      caricature::AdjustResult adjusted = caricature::Adjust(f.in_canonical, options.adjust_options);
      f.violations_before = static_cast<int>(adjusted.before.size());
      // An expression too far for this caricature (an extreme frown on an extreme brow): the
      // frame's motion is backed off until the adjustment can make it sound.
      for (double t : {0.75, 0.5, 0.25, 0.0}) {
        if (adjusted.ok()) break;
        f.motion_scale = t;
        adjusted = caricature::Adjust(frame_at(t), options.adjust_options);
      }
      f.violations_after = static_cast<int>(adjusted.after.size());
      f.adjustment_iod = adjusted.max_displacement_iod;
      f.in_canonical = adjusted.shape;
      AdjustmentSummary& sum = out.adjustments;
      sum.frames_violating_before += f.violations_before > 0;
      sum.frames_backed_off += f.motion_scale < 1.0;
      sum.frames_violating_after += f.violations_after > 0;
      sum.violations_before += f.violations_before;
      sum.violations_after += f.violations_after;
      sum.max_displacement_iod = std::max(sum.max_displacement_iod, f.adjustment_iod);
    }
    f.in_image = landmarks::Apply(out.image_from_canonical, f.in_canonical);
    out.frames.push_back(std::move(f));
    ReportProgress(progress, j + 1, total);
  }
  return out;
}

}  // namespace expcap::animation
