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
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.h"
#include "expcap/averaging/retarget.h"
#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "expcap/library/library.h"

namespace expcap::cli {
namespace {

struct RetargetArgs {
  std::string db, expression, person, face, output, overlay;
  int64_t entry = -1;
  double gain = 1.0;
  int frames = 0;
  double extrapolate = 0.0;
};

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Draws every part's contour of `shape_in_image` mapped by (scale, offset) into the canvas.
void DrawShape(cv::Mat& canvas, const landmarks::Shape& shape, double scale, const cv::Point2d& offset,
               const cv::Scalar& colour, int thickness) {
  auto to_px = [&](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround((p.x() - offset.x) * scale)),
                     static_cast<int>(std::lround((p.y() - offset.y) * scale)));
  };
  for (landmarks::Part part : landmarks::kAllParts) {
    const auto idx = landmarks::PartPoints(part);
    std::vector<cv::Point> pts;
    for (int i : idx) pts.push_back(to_px(shape[i]));
    cv::polylines(canvas, pts, landmarks::PartIsClosed(part), colour, thickness, cv::LINE_AA);
    for (const cv::Point& p : pts) cv::circle(canvas, p, thickness + 1, colour, cv::FILLED, cv::LINE_AA);
  }
}

// Overlay of the retargeted frames (red) on FACE's neutral (grey), framed around all of them.
// A .png shows the frame that moves furthest from the neutral; a video shows every frame.
void WriteOverlay(const landmarks::ShapeSequence& seq, const landmarks::Shape& neutral,
                  const std::filesystem::path& path, double fps) {
  double x0 = neutral[0].x(), x1 = x0, y0 = neutral[0].y(), y1 = y0;
  for (const auto& f : seq.frames) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) {
      x0 = std::min({x0, f.shape[i].x(), neutral[i].x()});
      x1 = std::max({x1, f.shape[i].x(), neutral[i].x()});
      y0 = std::min({y0, f.shape[i].y(), neutral[i].y()});
      y1 = std::max({y1, f.shape[i].y(), neutral[i].y()});
    }
  }
  const double margin = 0.1 * std::max(x1 - x0, y1 - y0) + 1.0;
  x0 -= margin, y0 -= margin, x1 += margin, y1 += margin;
  const double scale = 480.0 / std::max(x1 - x0, y1 - y0);  // fit in 480 px
  const int width = 2 * ((static_cast<int>(std::ceil((x1 - x0) * scale)) + 1) / 2);
  const int height = 2 * ((static_cast<int>(std::ceil((y1 - y0) * scale)) + 1) / 2);
  auto render = [&](const landmarks::Shape& s) {
    cv::Mat canvas(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
    DrawShape(canvas, neutral, scale, {x0, y0}, cv::Scalar(170, 170, 170), 1);
    DrawShape(canvas, s, scale, {x0, y0}, cv::Scalar(40, 40, 220), 2);
    return canvas;
  };
  const std::string ext = Lower(path.extension().string());
  if (ext == ".png" || ext == ".jpg") {
    size_t furthest = 0;
    double best = -1;
    for (size_t k = 0; k < seq.frames.size(); ++k) {
      double d = 0;
      for (int i = 0; i < landmarks::kNumPoints; ++i) d += (seq.frames[k].shape[i] - neutral[i]).squaredNorm();
      if (d > best) best = d, furthest = k;
    }
    std::vector<uchar> bytes;
    Require(cv::imencode(ext, render(seq.frames[furthest].shape), bytes),
            path.string() + ": cannot encode the overlay image");
    WriteFileAtomically(path, std::string(bytes.begin(), bytes.end()));
    return;
  }
  Require(ext == ".mp4" || ext == ".mkv" || ext == ".avi",
          "--overlay: expected OUT.png or OUT.mp4 (.mkv, .avi), got '" + path.string() + "'");
  capture::VideoWriterOptions vo;
  vo.fps = fps > 0 ? fps : 25.0;
  auto writer = capture::VideoWriter::Open(path, width, height, vo);
  for (const auto& f : seq.frames) writer->Write(render(f.shape));
  writer->Close();
}

void RunRetarget(const RetargetArgs& args) {
  averaging::RetargetOptions o;
  o.gain = args.gain;
  o.num_frames = args.frames;
  o.extrapolation = args.extrapolate;
  o.Check();
  if (!args.overlay.empty()) {
    const std::string ext = Lower(std::filesystem::path(args.overlay).extension().string());
    Require(ext == ".png" || ext == ".jpg" || ext == ".mp4" || ext == ".mkv" || ext == ".avi",
            "--overlay: expected OUT.png or OUT.mp4, got '" + args.overlay + "'");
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
  const std::string out_ext = Lower(std::filesystem::path(args.output).extension().string());
  if (out_ext == ".json") {
    landmarks::WriteSequenceJson(seq, args.output);
  } else {
    landmarks::WriteTrackCsv(seq, args.output);
  }
  if (!args.overlay.empty()) WriteOverlay(seq, face, args.overlay, seq.meta.fps);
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
  sub->add_option("--person", args->person, "Use this person's own expression, not the average");
  sub->add_option("--entry", args->entry, "Use this entry id, not the average");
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
