// expcap retarget --db LIB --expression NAME [--person ID] --face FACE -o OUT.csv [--gain G]
// [--frames N] [--extrapolate E] [--overlay OUT.png|OUT.mp4]: puts a library expression (the
// average, or one person's own with --person) onto another face (paper 6.2 step 3, 6.3). The
// motion is applied in FACE's canonical frame and mapped back to FACE's image pixels.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/averaging/retarget.h"
#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/capture/image_io.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "expcap/library/library.h"
#include "expcap/viz/draw_shape.h"

namespace expcap::cli {
namespace {

struct RetargetArgs {
  std::string db, expression, person, face, output, overlay;
  int64_t entry = -1;
  double gain = 1.0;
  int frames = 0;
  double extrapolate = 0.0;
};

// FACE's neutral (thin, blue-grey) over the retargeted frame (thick, red), both mapped into a
// canvas of about 640 px framed around every frame, with a legend line at the top: the neutral is
// drawn last so that where the two coincide (most of the face) both stay visible.
class OverlayRenderer {
 public:
  OverlayRenderer(const landmarks::ShapeSequence& seq, const landmarks::Shape& neutral,
                  std::string expression)
      : neutral_(neutral), expression_(std::move(expression)) {
    double x0 = neutral[0].x(), x1 = x0, y0 = neutral[0].y(), y1 = y0;
    auto extend = [&](const Eigen::Vector2d& p) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return;
      x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
      y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
    };
    for (int i = 0; i < landmarks::kNumPoints; ++i) extend(neutral[i]);
    for (const auto& f : seq.frames) {
      for (int i = 0; i < landmarks::kNumPoints; ++i) extend(f.shape[i]);
    }
    const double margin = 0.08 * std::max(x1 - x0, y1 - y0) + 1.0;
    scale_ = kFacePx / std::max(x1 - x0 + 2 * margin, y1 - y0 + 2 * margin);
    origin_ = {x0 - margin, y0 - margin};
    // Even sizes: H.264 with 4:2:0 chroma needs them.
    width_ = 2 * ((static_cast<int>(std::ceil((x1 - x0 + 2 * margin) * scale_)) + 1) / 2);
    height_ = 2 * ((static_cast<int>(std::ceil((y1 - y0 + 2 * margin) * scale_)) + kLegendPx + 1) / 2);
  }
  int width() const { return width_; }
  int height() const { return height_; }

  cv::Mat Render(const landmarks::Shape& shape, size_t frame, size_t frames) const {
    cv::Mat canvas(height_, width_, CV_8UC3, cv::Scalar(255, 255, 255));
    viz::DrawShapeOptions moved;
    moved.colour = kMovedColour;
    moved.line_width = 3;
    moved.point_radius = 3.5;
    viz::DrawShape(canvas, ToCanvas(shape), moved);
    viz::DrawShapeOptions still;
    still.colour = kNeutralColour;
    still.line_width = 1;
    still.point_radius = 2;
    viz::DrawShape(canvas, ToCanvas(neutral_), still);
    const std::string moved_text =
        "red: '" + expression_ + "', frame " + std::to_string(frame + 1) + "/" + std::to_string(frames);
    cv::putText(canvas, moved_text, {10, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kMovedColour, 1, cv::LINE_AA);
    cv::putText(canvas, "blue: neutral face", {10, 44}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kNeutralColour, 1,
                cv::LINE_AA);
    return canvas;
  }

 private:
  static constexpr double kFacePx = 640.0;  // the face's larger side on the canvas
  static constexpr int kLegendPx = 52;      // room above the face for the two legend lines
  inline static const cv::Scalar kMovedColour{40, 40, 220};     // BGR red
  inline static const cv::Scalar kNeutralColour{160, 90, 30};   // BGR dark blue

  landmarks::Shape ToCanvas(const landmarks::Shape& s) const {
    landmarks::Shape out;
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      out[i] = {(s[i].x() - origin_.x()) * scale_, (s[i].y() - origin_.y()) * scale_ + kLegendPx};
    }
    return out;
  }

  landmarks::Shape neutral_;
  std::string expression_;
  double scale_ = 1;
  Eigen::Vector2d origin_{0, 0};
  int width_ = 0, height_ = 0;
};

// A still image (.png, .jpg) shows the frame that moves furthest from the neutral; a video
// (.mp4, .mkv, .avi) shows every frame.
void WriteOverlay(const landmarks::ShapeSequence& seq, const landmarks::Shape& neutral,
                  const std::string& expression, const std::filesystem::path& path, double fps) {
  Require(!seq.frames.empty(), "--overlay " + path.string() + ": no frame to draw");
  const OverlayRenderer renderer(seq, neutral, expression);
  const std::string ext = LowerExtension(path);
  if (ext == ".png" || ext == ".jpg") {
    size_t furthest = 0;
    double best = -1;
    for (size_t k = 0; k < seq.frames.size(); ++k) {
      double d = 0;
      for (int i = 0; i < landmarks::kNumPoints; ++i) d += (seq.frames[k].shape[i] - neutral[i]).squaredNorm();
      if (d > best) best = d, furthest = k;
    }
    std::vector<uchar> bytes;
    Require(capture::EncodeImage(ext, renderer.Render(seq.frames[furthest].shape, furthest, seq.frames.size()), bytes),
            path.string() + ": cannot encode the overlay image");
    WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
    return;
  }
  capture::VideoWriterOptions vo;
  vo.fps = fps > 0 ? fps : 25.0;
  auto writer = capture::VideoWriter::Open(path, renderer.width(), renderer.height(), vo);
  for (size_t k = 0; k < seq.frames.size(); ++k) {
    writer->Write(renderer.Render(seq.frames[k].shape, k, seq.frames.size()));
  }
  writer->Close();
}

void RunRetarget(const RetargetArgs& args) {
  averaging::RetargetOptions o;
  o.gain = args.gain;
  o.num_frames = args.frames;
  o.extrapolation = args.extrapolate;
  o.Check();
  // Every output checked before anything is read or written: a failure leaves files as they were.
  RequireExtension(args.output, {".csv", ".json"}, "--output", "a .csv or .json track file name");
  RequireOutputFolder(args.output, "--output");
  RequireNotAnInput(args.output, args.face, "--output", "face file (--face)");
  RequireNotAnInput(args.output, args.db, "--output", "library (--db)");
  if (!args.overlay.empty()) {
    RequireExtension(args.overlay, {".png", ".jpg", ".mp4", ".mkv", ".avi"}, "--overlay",
                     "OUT.png (.jpg) or OUT.mp4 (.mkv, .avi)");
    RequireOutputFolder(args.overlay, "--overlay");
    RequireNotAnInput(args.overlay, args.face, "--overlay", "face file (--face)");
    RequireNotAnInput(args.overlay, args.db, "--overlay", "library (--db)");
    RequireNotAnInput(args.overlay, args.output, "--overlay", "output track (--output)");
  }
  library::LibraryOptions lo;
  lo.create_if_missing = false;
  library::Library lib(args.db, lo);
  averaging::Expression expression;
  std::string what;
  if (args.entry >= 0) {
    const library::Entry e = lib.Get(args.entry);
    Require(e.expression == args.expression, args.db + ": entry " + std::to_string(args.entry) +
                                                 " is '" + e.expression + "', not '" + args.expression + "'");
    expression = e.AsExpression();
    what = "entry " + std::to_string(e.id) + " of person '" + e.person + "'";
  } else if (!args.person.empty()) {
    const auto entries = lib.Find(args.expression, args.person);
    Require(!entries.empty(), args.db + ": person '" + args.person + "' has no '" + args.expression +
                                  "' entry (see `expcap library list`)");
    expression = entries.back().AsExpression();  // the latest one added
    what = "entry " + std::to_string(entries.back().id) + " of person '" + args.person + "'";
  } else {
    const auto average = lib.GetAverage(args.expression);
    Require(average.has_value(), args.db + ": no average of '" + args.expression +
                                     "' (build it with `expcap library average --expression " +
                                     args.expression + "`, or give --person)");
    expression = average->expression;
    what = "average of " + std::to_string(expression.contributors.size()) + " contributor(s)";
  }
  const landmarks::Shape face = landmarks::ReadFirstShape(args.face);
  landmarks::ShapeSequence seq = averaging::Retarget(expression, face, o);
  seq.meta.source = args.face;
  seq.meta.generator = std::string("expcap ") + EXPCAP_VERSION + " retarget";
  seq.meta.settings_json = nlohmann::json{{"db", args.db},
                                          {"expression", args.expression},
                                          {"from", what},
                                          {"gain", args.gain},
                                          {"frames", args.frames},
                                          {"extrapolate", args.extrapolate}}
                               .dump();
  // The overlay (an encoder that can fail) first, the track last: a failed overlay leaves an
  // existing output track as it was.
  if (!args.overlay.empty()) WriteOverlay(seq, face, args.expression, args.overlay, seq.meta.fps);
  if (LowerExtension(args.output) == ".json") {
    landmarks::WriteSequenceJson(seq, args.output);
  } else {
    landmarks::WriteTrackCsv(seq, args.output);
  }
  std::printf("retargeted '%s' (%s) onto %s: %zu frames, gain %.3g -> %s\n", args.expression.c_str(),
              what.c_str(), args.face.c_str(), seq.frames.size(), args.gain, args.output.c_str());
}

}  // namespace

void RegisterRetarget(CLI::App& app, const GlobalFlags&) {
  auto args = std::make_shared<RetargetArgs>();
  CLI::App* sub = app.add_subcommand(
      "retarget", "Put a library expression onto another person's neutral face (track CSV out)");
  sub->add_option("--db", args->db, "Library file (SQLite)")->required();
  sub->add_option("--expression", args->expression, "Expression name")->required();
  CLI::Option* person =
      sub->add_option("--person", args->person, "Use this person's own expression, not the average");
  sub->add_option("--entry", args->entry, "Use this entry id, not the average")->excludes(person);
  sub->add_option("--face", args->face, "Target neutral face: points file or track (first frame)")
      ->required();
  sub->add_option("-o,--output", args->output, "Output track (.csv, or .json)")->required();
  sub->add_option("--gain", args->gain, "Gain on the motion (1: as recorded)")->capture_default_str();
  sub->add_option("--frames", args->frames, "Output frames (0: the expression's own)")
      ->capture_default_str();
  sub->add_option("--extrapolate", args->extrapolate,
                  "Linear extrapolation beyond the apex, fraction of onset-to-apex (paper 6.3)")
      ->capture_default_str();
  sub->add_option("--overlay", args->overlay, "Also draw the result: OUT.png (apex) or OUT.mp4");
  sub->callback([args] { RunRetarget(*args); });
}

}  // namespace expcap::cli
