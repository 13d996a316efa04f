#include "expcap/averaging/retarget.h"

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "expcap/averaging/align.h"
#include "expcap/base/error.h"
#include "expcap/normalize/canonical.h"

namespace expcap::averaging {

using landmarks::Shape;

void RetargetOptions::Check() const {
  // A gain beyond 10 throws points far outside any face: refuse it rather than draw nonsense.
  Require(std::isfinite(gain) && gain >= 0 && gain <= 10,
          "retarget options: gain must be in [0, 10], got " + std::to_string(gain));
  Require(num_frames == 0 || (num_frames >= 2 && num_frames <= kMaxAverageFrames),
          "retarget options: num_frames must be 0 (keep) or in [2, " +
              std::to_string(kMaxAverageFrames) + "], got " + std::to_string(num_frames));
  Require(std::isfinite(extrapolation) && extrapolation >= 0 && extrapolation <= 10,
          "retarget options: extrapolation must be in [0, 10], got " +
              std::to_string(extrapolation));
  Require(std::isfinite(fps) && fps >= 0,
          "retarget options: fps must be >= 0 (0: the expression's), got " + std::to_string(fps));
}

int RetargetOwnFrames(const Expression& expression, const RetargetOptions& options) {
  if (options.extrapolation <= 0) return expression.num_frames();
  return expression.apex_index + 1 +
         std::max(1, static_cast<int>(std::lround(options.extrapolation * expression.apex_index)));
}

std::vector<Shape> RetargetDisplacements(const Expression& expression,
                                         const RetargetOptions& options) {
  options.Check();
  expression.Check();
  std::vector<Shape> track = expression.mean_displacement;
  if (options.extrapolation > 0) {
    // Paper 6.3: "motion data may be linearly extrapolated along the time axis". The straight
    // line from the first frame through the apex is continued past the apex.
    const int apex = expression.apex_index;
    Require(apex >= 1, "retarget: cannot extrapolate expression '" + expression.name +
                           "': its apex is its first frame");
    track.resize(static_cast<size_t>(apex) + 1);
    const Shape slope = (track[static_cast<size_t>(apex)] - track[0]) * (1.0 / apex);
    const int extra = RetargetOwnFrames(expression, options) - apex - 1;
    for (int j = 1; j <= extra; ++j) {
      track.push_back(track[static_cast<size_t>(apex)] + slope * static_cast<double>(j));
    }
  }
  if (options.num_frames > 0) track = ResampleLinear(track, options.num_frames);
  return track;
}

double RetargetFps(const Expression& expression, const RetargetOptions& options) {
  if (options.fps > 0) return options.fps;
  const int own_frames = RetargetOwnFrames(expression, options);
  const int frames = options.num_frames > 0 ? options.num_frames : own_frames;
  return own_frames > 1 && frames > 1
             ? expression.fps * (static_cast<double>(frames) - 1) / (own_frames - 1)
             : expression.fps;
}

landmarks::ShapeSequence Retarget(const Expression& expression, const Shape& neutral_in_image,
                                  const RetargetOptions& options) {
  Require(neutral_in_image.AllFinite(), "retarget: the target face has non-finite points");
  const std::vector<Shape> track = RetargetDisplacements(expression, options);
  const double fps = RetargetFps(expression, options);

  landmarks::Affine2d canonical_from_image;
  try {
    canonical_from_image = normalize::TriangleCanonicalFromImage(neutral_in_image);
  } catch (const Error& e) {
    throw Error(std::string("retarget: the target face cannot be normalised: ") + e.what());
  }
  const landmarks::Affine2d image_from_canonical = landmarks::Inverse(canonical_from_image);
  const Shape neutral_in_canonical = landmarks::Apply(canonical_from_image, neutral_in_image);

  landmarks::ShapeSequence out;
  out.meta.source = "expression:" + expression.name;
  out.meta.fps = fps;
  out.meta.coordinate_frame = "image";
  out.meta.generator = "expcap retarget";
  out.meta.settings_json = nlohmann::json{{"expression", expression.name},
                                          {"kind", ExpressionKindName(expression.kind)},
                                          {"gain", options.gain},
                                          {"num_frames", options.num_frames},
                                          {"extrapolation", options.extrapolation},
                                          {"fps", fps}}
                               .dump();
  for (size_t k = 0; k < track.size(); ++k) {
    landmarks::FrameRecord f;
    f.frame_index = static_cast<int64_t>(k);
    f.timestamp_s = static_cast<double>(k) / fps;
    f.success = true;
    f.confidence = 1.0;
    f.shape = landmarks::Apply(image_from_canonical, neutral_in_canonical + track[k] * options.gain);
    out.frames.push_back(std::move(f));
  }
  return out;
}

}  // namespace expcap::averaging
