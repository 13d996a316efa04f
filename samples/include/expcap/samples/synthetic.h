// Synthetic face videos with exact 59-point ground truth: the known motion against which the
// paper's method (section 6: tracking 6.1, normalisation and averaging 6.2) is checked.
//
// How a frame is made (so that the texture under every truth point is the same material in every
// frame): each person's neutral face is rendered once as a texture in the face frame; frame k warps
// it piecewise-affinely (triangles over the 59 points plus derived inner-lip points and fixed
// forehead/hair/border points) from the neutral shape to TruthInFace(k), then by the head motion
// ImageFromFace(k) into the image, over a static non-skin background. Eyeballs and the mouth
// cavity move rigidly with the head and show only inside the current eye / inner-lip outline.
// Lighting drift and sensor noise follow; compression comes from the video writer (crf).
// Everything is deterministic in (Person, ClipOptions): the same inputs give identical frames.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "expcap/base/progress.h"
#include "expcap/landmarks/shape.h"

namespace expcap::samples {

// The four expressions of the paper (6.2) and neutral.
enum class Expression { kNeutral, kHappiness, kAnger, kFear, kSurprise };
inline constexpr int kNumExpressions = 5;
inline constexpr std::array<Expression, kNumExpressions> kAllExpressions = {
    Expression::kNeutral, Expression::kHappiness, Expression::kAnger, Expression::kFear,
    Expression::kSurprise};

std::string_view ExpressionName(Expression e);  // "neutral", "happiness", "anger", "fear", "surprise"
std::optional<Expression> ExpressionFromName(std::string_view name);

// Colours are 8-bit BGR.
struct Appearance {
  cv::Vec3b skin{150, 175, 215};
  cv::Vec3b hair{40, 50, 70};
  cv::Vec3b brow{35, 45, 60};
  cv::Vec3b iris{140, 110, 60};
  cv::Vec3b lips{110, 110, 190};
  cv::Vec3b background_a{120, 90, 60};   // two non-skin colours the background mixes
  cv::Vec3b background_b{90, 120, 70};
  double freckles = 0.0;       // 0 none .. 1 many
  double skin_roughness = 1.0; // amplitude factor of the multi-scale skin noise
  double brow_thickness = 1.0; // relative
  double hair_length = 1.0;    // relative: how far the hair comes down the sides
  // Hairline height above the eye line, IOD; 0: drawn per person in [0.72, 0.92] (the same draw
  // is made either way, so setting it changes nothing else of the person's face).
  double forehead_height = 0.0;
};

// Face frame: the person's upright face in pixels at base scale, origin at the midpoint of the
// outer eye corners (points 35, 44), x towards point 44, y down.
struct Person {
  int id = 0;
  uint64_t seed = 0;
  landmarks::Shape neutral_in_face;  // 59 points, face frame pixels
  double face_scale_px = 100.0;      // IOD of the population-mean face in this face frame (the
                                     // iod_px given to MakePerson); the person's own IOD differs
  double expression_gain = 1.0;      // multiplies the population-mean displacement
  double onset_delay_s = 0.2;        // time from clip start to the start of the rise, seconds
  double speed = 1.0;                // > 1: rises and relaxes faster
  // Personal style per expression: added to gain * mean, in IOD units, face frame.
  std::array<landmarks::Shape, kNumExpressions> style_in_iod;
  Appearance look;
  // Set by MakePhotoPerson: a photograph is the face instead of the drawn one (8-bit BGR), and
  // the similarity that takes face-frame pixels into its pixels. Empty: the drawn face.
  cv::Mat photo_bgr;
  landmarks::Affine2d photo_from_face = landmarks::Affine2d::Zero();
  std::string photo_name;  // for the clip's settings
};

// A person whose geometry (eye size and spacing, nose length and width, mouth width, lip
// thickness, jaw width, chin, brow height and arch), appearance and timing are drawn from `seed`
// around the mean face (see synthetic.cc for where the mean comes from). Same (id, seed) -> same
// person. iod_px: IOD of the mean face in face-frame pixels.
Person MakePerson(int id, uint64_t seed, double iod_px = 100.0);

// A person whose face is a photograph: `points_in_photo` (its 59 points in photo pixels, e.g. a
// .pts annotation or dlib's detection) become the neutral shape, turned upright and scaled to an
// IOD of iod_px. Frames warp the photo itself through the mesh (skin, brows, lashes and lips as
// photographed; the eyes inside the lids move with the head, as eyeballs do), so a detector or
// a tracker meets real skin, and the truth stays exact: the material under each truth point is
// the photographed point in every frame (issue 7: dlib reads the drawn faces 3.8-5.5 % IOD off,
// real ones ~1.3 %). Expression style, timing and the mouth's interior come from (id, seed) as in
// MakePerson. The photo's mouth should be closed: the lips part from where it shows them.
// Throws expcap::Error for an empty photo, non-finite points, or an IOD under 10 photo pixels.
Person MakePhotoPerson(int id, uint64_t seed, const cv::Mat& photo_bgr,
                       const landmarks::Shape& points_in_photo, double iod_px = 100.0,
                       std::string name = "");

// The mean neutral 59-point face, in IOD units in the face frame (origin eye midpoint, IOD 1).
landmarks::Shape MeanNeutralShape();

// Population-mean displacement from neutral at full apex (intensity 1), per point, in units of the
// person's inter-ocular distance, in the face frame. Zero for kNeutral.
landmarks::Shape MeanExpressionDisplacement(Expression e);

// This person's own displacement at intensity a (0 neutral, 1 apex, > 1 extrapolates), in
// face-frame pixels: iod * a * (gain * mean + personal style), iod = the person's |p35 - p44|.
// Throws expcap::Error for a non-finite intensity.
landmarks::Shape PersonExpressionDisplacement(const Person& person, Expression e,
                                              double intensity);

// Head motion: smooth sinusoids with seed-dependent phases. Amplitudes: translation in image
// pixels, in-plane rotation in degrees, scale as a relative change (0.05 = +-5 %).
struct HeadMotion {
  double translation_px = 0, rotation_deg = 0, scale = 0, period_s = 3.0;
  void Check() const;
};

struct ClipOptions {
  Expression expression = Expression::kHappiness;
  int width = 640, height = 480;  // pixels
  int frames = 75;
  double fps = 25;
  double iod_px = 100;         // IOD of the mean face in the image at rest, pixels
  HeadMotion head;
  double lighting_drift = 0;   // 0 none .. 1 strong (global gain +-15 % and a moving gradient)
  double noise_sigma = 0;      // Gaussian sensor noise, 8-bit grey levels
  bool relax = true;           // expression relaxes towards neutral after the apex
  // What real talking faces add (issue 7), all off by default so existing clips stay identical:
  // out-of-plane head turn (yaw about the vertical axis), amplitude in degrees (<= 30): every
  // point moves sideways by its depth in a mean face depth model (nose tip most, ears least)
  // times sin(yaw), and the texture with it (orthographic projection, the head outline stays);
  double yaw_deg = 0;
  // blinks every this many seconds (0: none): the upper lids close onto the lower ones in 0.1 s
  // and open in 0.15 s;
  double blink_every_s = 0;
  // talking: the mouth opens and closes at syllable rate (~4 Hz, varying depth) by up to this
  // many IOD (lower lip and chin down; 0: none; <= 0.5);
  double talk = 0;
  // motion blur: exposure as a fraction of the frame interval (0: none .. 1): the frame is
  // smeared along the head's image motion during the exposure (truth at mid-exposure).
  double motion_blur = 0;
  uint64_t seed = 1;           // head motion phases, background, noise
  int crf = 18;                // video writer quality (WriteClip only)
  void Check() const;          // throws expcap::Error naming the bad field
};

// Expression intensity at time t_s (seconds from clip start): 0 until the person's onset delay,
// a smooth rise to 1 (apex), a hold, then (relax) a smooth fall back towards 0. The phases are
// fractions of the clip length scaled by the person's speed, so every clip reaches its apex.
double IntensityAt(const Person& person, const ClipOptions& options, double t_s);

// Renders one clip in memory; deterministic, no encoding. Construction renders the person's
// textures once (tens of ms); RenderFrame then takes a few ms at 640x480.
class ClipGenerator {
 public:
  ClipGenerator(const Person& person, const ClipOptions& options);
  ~ClipGenerator();
  ClipGenerator(const ClipGenerator&);
  ClipGenerator& operator=(const ClipGenerator&);
  ClipGenerator(ClipGenerator&&) noexcept;
  ClipGenerator& operator=(ClipGenerator&&) noexcept;

  int num_frames() const;
  double TimestampOf(int k) const;  // k / fps, seconds
  // Frame k as 8-bit BGR width x height; *truth_in_image (if given) gets its exact 59 points.
  cv::Mat RenderFrame(int k, landmarks::Shape* truth_in_image = nullptr) const;
  // Where frame k shows hair: coverage 0..255 (CV_8U, width x height), the ground truth of hair
  // extraction (caricature/hair.h). Hair never covers the visible face or the jaw points.
  cv::Mat RenderHairMask(int k) const;
  landmarks::Shape TruthInFace(int k) const;       // neutral + displacement, before head motion
  landmarks::Affine2d ImageFromFace(int k) const;  // head motion of frame k (a similarity)
  landmarks::Shape TruthInImage(int k) const;      // ImageFromFace(k) applied to TruthInFace(k)
  // All frames' truth in image pixels with metadata (fps, size, generator "expcap synth",
  // settings_json with person id, expression, seed...); `source` names the video if any.
  landmarks::ShapeSequence TruthSequence(const std::string& source = "") const;

  const Person& person() const;
  const ClipOptions& options() const;

  struct Model;

 private:
  std::shared_ptr<const Model> model_;
};

// JSON text of the settings that made a clip (person, expression, seed, options).
std::string ClipSettingsJson(const Person& person, const ClipOptions& options);

struct WrittenClip {
  std::filesystem::path video, truth_csv, truth_json;
  int frames = 0;
};
// Writes <dir>/<name>.mp4 (through capture::VideoWriter), <name>.truth.csv, <name>.truth.json.
// Creates `dir` if missing. Throws expcap::Error. progress: (frames done, total).
WrittenClip WriteClip(const Person& person, const ClipOptions& options,
                      const std::filesystem::path& dir, const std::string& name,
                      ProgressFn progress = {});

}  // namespace expcap::samples
