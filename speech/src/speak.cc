#include "expcap/speech/speak.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/capture/video_writer.h"
#include "expcap/landmarks/formats.h"
#include "expcap/viz/draw_shape.h"

namespace expcap::speech {

void SpeakOptions::Check() const {
  text.Check();
  timing.Check();
  sequence.Check();
  Require(std::isfinite(fps) && fps >= 1 && fps <= 120, "frame rate must be in [1, 120], got " + std::to_string(fps));
}

void SpeechRenderOptions::Check() const {
  Require(face_px >= 64 && face_px <= 4096, "face size must be in [64, 4096] px");
  Require(std::isfinite(line_width) && line_width > 0 && line_width <= 20, "line width must be in (0, 20] px");
}

Utterance Speak(const MouthModel& model, std::string_view text, const SpeakOptions& options) {
  options.Check();
  Utterance u;
  u.text = std::string(text);
  u.fps = options.fps;
  u.closed_mouth = model.Shape(Viseme::kClosed);
  u.reading = ReadText(text, options.text);
  const std::vector<Phoneme> modelled = TimeMorae(u.reading.morae, options.timing);
  if (options.audio) {
    SynthOptions so = options.synth;
    so.morae_per_second = options.timing.morae_per_second;
    u.audio = Synthesize(MoraeToKana(u.reading.morae), so);
    u.phonemes = AlignToSynthesis(modelled, *u.audio);
    u.timing_source = "espeak-ng";
  } else {
    u.phonemes = modelled;
    u.timing_source = "mora model";
  }
  u.cues = MouthCues(u.phonemes, options.sequence);
  // The video lasts whole frames covering both the cues and the audio; the last cue (rest) and the
  // audio (silence) are extended to that length, so both streams end together.
  double end = u.cues.back().end_s;
  if (u.audio) end = std::max(end, u.audio->duration_s());
  const auto frames = static_cast<size_t>(std::ceil(end * u.fps - 1e-9));
  u.duration_s = static_cast<double>(frames) / u.fps;
  u.cues.back().end_s = u.duration_s;
  if (u.audio) {
    u.audio->samples.resize(static_cast<size_t>(std::lround(u.duration_s * u.audio->sample_rate)), 0);
  }
  u.frames = Animate(model, u.cues, u.fps, options.sequence);
  u.frames.resize(frames, u.frames.empty() ? model.Shape(Viseme::kRest) : u.frames.back());
  return u;
}

namespace {

std::string PhonemeKindName(PhonemeKind k) {
  switch (k) {
    case PhonemeKind::kConsonant: return "consonant";
    case PhonemeKind::kVowel: return "vowel";
    case PhonemeKind::kNasal: return "nasal";
    case PhonemeKind::kSokuon: return "sokuon";
    case PhonemeKind::kPause: return "pause";
  }
  return "pause";
}

double Round(double t) { return std::round(t * 1e4) / 1e4; }

}  // namespace

void WriteCuesJson(const Utterance& u, const std::filesystem::path& path, const std::string& source) {
  nlohmann::ordered_json j;
  j["metadata"] = {{"soundFile", source},
                   {"duration", Round(u.duration_s)},
                   {"text", u.text},
                   {"kana", MoraeToKana(u.reading.morae)},
                   {"romaji", MoraeToRomaji(u.reading.morae)},
                   {"timing", u.timing_source},
                   {"fps", u.fps},
                   {"generator", "expcap speak"}};
  nlohmann::ordered_json cues = nlohmann::ordered_json::array();
  for (const auto& c : u.cues) {
    cues.push_back({{"start", Round(c.start_s)}, {"end", Round(c.end_s)}, {"value", std::string(VisemeName(c.value))}});
  }
  j["mouthCues"] = cues;
  nlohmann::ordered_json ph = nlohmann::ordered_json::array();
  for (const auto& p : u.phonemes) {
    ph.push_back({{"start", Round(p.start_s)}, {"end", Round(p.end_s)}, {"phoneme", p.symbol},
                  {"kind", PhonemeKindName(p.kind)}});
  }
  j["phonemes"] = ph;
  WriteFileAtomically(path, j.dump(2) + "\n");
}

void WriteCuesTsv(const Utterance& u, const std::filesystem::path& path) {
  std::ostringstream out;
  char line[128];
  for (const auto& c : u.cues) {
    std::snprintf(line, sizeof line, "%.4f\t%s\n", c.start_s, std::string(VisemeName(c.value)).c_str());
    out << line;
  }
  std::snprintf(line, sizeof line, "%.4f\trest\n", u.duration_s);
  out << line;
  out << "# phonemes: start\tend\tphoneme\n";
  for (const auto& p : u.phonemes) {
    std::snprintf(line, sizeof line, "# %.4f\t%.4f\t%s\n", p.start_s, p.end_s, p.symbol.c_str());
    out << line;
  }
  WriteFileAtomically(path, out.str());
}

void WriteSpeechTrackCsv(const Utterance& u, const std::filesystem::path& path, const std::string& source) {
  landmarks::ShapeSequence seq;
  seq.meta.source = source;
  seq.meta.fps = u.fps;
  seq.meta.generator = "expcap speak";
  for (size_t i = 0; i < u.frames.size(); ++i) {
    landmarks::FrameRecord f;
    f.frame_index = static_cast<int64_t>(i);
    f.timestamp_s = static_cast<double>(i) / u.fps;
    f.success = true;
    f.confidence = 1.0;
    f.shape = u.frames[i];
    seq.frames.push_back(std::move(f));
  }
  landmarks::WriteTrackCsv(seq, path);
}

namespace {

// Face units -> canvas pixels: the box around all shapes with an 8 % margin, scaled so that its
// larger side is face_px; even canvas sizes (H.264 4:2:0).
class Canvas {
 public:
  Canvas(const std::vector<landmarks::Shape>& shapes, int face_px, int extra_bottom = 0) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& s : shapes) {
      for (int k = 0; k < landmarks::kNumPoints; ++k) {
        x0 = std::min(x0, s[k].x()), x1 = std::max(x1, s[k].x());
        y0 = std::min(y0, s[k].y()), y1 = std::max(y1, s[k].y());
      }
    }
    const double margin = 0.08 * std::max(x1 - x0, y1 - y0) + 1e-9;
    scale_ = face_px / std::max(x1 - x0 + 2 * margin, y1 - y0 + 2 * margin);
    origin_ = {x0 - margin, y0 - margin};
    width_ = 2 * ((static_cast<int>(std::ceil((x1 - x0 + 2 * margin) * scale_)) + 1) / 2);
    height_ = 2 * ((static_cast<int>(std::ceil((y1 - y0 + 2 * margin) * scale_)) + extra_bottom + 1) / 2);
  }
  int width() const { return width_; }
  int height() const { return height_; }
  landmarks::Shape Map(const landmarks::Shape& s) const {
    landmarks::Shape out;
    for (int k = 0; k < landmarks::kNumPoints; ++k) out[k] = (s[k] - origin_) * scale_;
    return out;
  }

 private:
  double scale_ = 1;
  Eigen::Vector2d origin_{0, 0};
  int width_ = 0, height_ = 0;
};

cv::Point ToPoint(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16))};
}

// One frame: the lips filled (outer contour), the opening between them dark, then the part
// contours on top. The inner lips, which the scheme does not track, are placed for drawing only:
// each outer lip point keeps the offset to the seam it had in the closed mouth (the seam dividing
// facing upper and lower points in proportion to the fitted thicknesses T_up and T_low), so the
// closed mouth shows no opening and an open one shows exactly the opening the model added.
void DrawFace(cv::Mat& canvas, const landmarks::Shape& shape_px, const landmarks::Shape& closed_px,
              const SpeechRenderOptions& render) {
  std::vector<cv::Point> outer;
  for (int k : landmarks::PartPoints(landmarks::Part::kMouth)) outer.push_back(ToPoint(shape_px[k]));
  cv::fillPoly(canvas, std::vector<std::vector<cv::Point>>{outer}, cv::Scalar(150, 150, 225), cv::LINE_AA, 4);
  const ClosedMouth c = FitClosedMouth(closed_px);
  const MouthFrame cf = c.frame, f = MouthFrameOf(shape_px);
  const double share = c.thickness() > 0 ? c.upper_thickness / c.thickness() : 0.5;
  constexpr std::array<int, 5> kUpper = {48, 49, 50, 51, 52}, kLower = {58, 57, 56, 55, 54};
  std::array<Eigen::Vector2d, 5> up, low;
  for (size_t k = 0; k < 5; ++k) {
    const double yu = cf.ToMouth(closed_px[kUpper[k]]).y(), yl = cf.ToMouth(closed_px[kLower[k]]).y();
    const double seam = yu + share * (yl - yu);
    up[k] = f.ToMouth(shape_px[kUpper[k]]) + Eigen::Vector2d(0, seam - yu);
    low[k] = f.ToMouth(shape_px[kLower[k]]) + Eigen::Vector2d(0, seam - yl);
  }
  for (size_t k = 0; k < 5; ++k) low[k].y() = std::max(low[k].y(), up[k].y());  // lips never cross
  std::vector<Eigen::Vector2d> inner = {f.ToMouth(shape_px[47])};
  for (size_t k = 0; k < 5; ++k) inner.push_back(up[k]);
  inner.push_back(f.ToMouth(shape_px[53]));
  for (size_t k = 5; k-- > 0;) inner.push_back(low[k]);
  // Open when the lips part by more than half a pixel somewhere (facing points, at the seam).
  double gap = 0;
  for (size_t k = 0; k < 5; ++k) gap = std::max(gap, low[k].y() - up[k].y());
  const bool open = gap > 0.5;
  if (open) {
    std::vector<cv::Point> poly;
    for (const auto& m : inner) poly.push_back(ToPoint(f.ToFace(m)));
    cv::fillPoly(canvas, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(40, 30, 70), cv::LINE_AA, 4);
  }
  viz::DrawShapeOptions o;
  o.points = render.show_points;
  o.line_width = render.line_width;
  o.point_radius = 1.5 * render.line_width;
  o.colour = cv::Scalar(40, 40, 40);
  viz::DrawShape(canvas, shape_px, o);
}

}  // namespace

void WriteSpeechVideo(const Utterance& u, const std::filesystem::path& path, const SpeechRenderOptions& render,
                      const ProgressFn& progress) {
  render.Check();
  Require(!u.frames.empty(), "nothing to render: no frames");
  const Canvas canvas(u.frames, render.face_px);
  const landmarks::Shape closed = canvas.Map(u.closed_mouth);
  capture::VideoWriterOptions vo;
  vo.fps = u.fps;
  if (u.audio) vo.audio.sample_rate = u.audio->sample_rate;
  auto writer = capture::VideoWriter::Open(path, canvas.width(), canvas.height(), vo);
  if (u.audio) writer->WriteAudio(u.audio->samples);
  const auto total = static_cast<int64_t>(u.frames.size());
  for (size_t i = 0; i < u.frames.size(); ++i) {
    cv::Mat frame(canvas.height(), canvas.width(), CV_8UC3, cv::Scalar(255, 255, 255));
    DrawFace(frame, canvas.Map(u.frames[i]), closed, render);
    writer->Write(frame);
    ReportProgress(progress, static_cast<int64_t>(i) + 1, total);
  }
  writer->Close();
}

void WriteMouthSheet(const MouthModel& model, const std::filesystem::path& path, const std::string& title,
                     const SpeechRenderOptions& render) {
  render.Check();
  const std::vector<Viseme> shown = {Viseme::kClosed, Viseme::kA, Viseme::kI, Viseme::kU, Viseme::kE, Viseme::kO};
  std::vector<landmarks::Shape> all = {model.face()};
  for (Viseme v : shown) all.push_back(model.Shape(v));
  const int panel_px = std::min(render.face_px, 360);
  constexpr int kCaption = 44;
  const Canvas canvas(all, panel_px, kCaption);
  const landmarks::Shape closed = canvas.Map(model.Shape(Viseme::kClosed));
  const int cols = 4, rows = 2, title_px = 34;
  cv::Mat sheet(title_px + rows * canvas.height(), cols * canvas.width(), CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(sheet, title, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const double w0 = model.closed().width;
  auto panel = [&](int index, const landmarks::Shape& shape, const std::string& label, const std::string& caption) {
    const cv::Rect r((index % cols) * canvas.width(), title_px + (index / cols) * canvas.height(), canvas.width(),
                     canvas.height());
    cv::Mat roi = sheet(r);
    DrawFace(roi, canvas.Map(shape), closed, render);
    cv::rectangle(sheet, r, cv::Scalar(200, 200, 200), 1);
    cv::putText(roi, label, {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 160), 2, cv::LINE_AA);
    cv::putText(roi, caption, {8, canvas.height() - 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(60, 60, 60), 1,
                cv::LINE_AA);
  };
  char buf[160];
  std::snprintf(buf, sizeof buf, "W0 %.1f, T %.1f", w0, model.closed().thickness());
  panel(0, model.face(), "(a) input", buf);
  const char* letters = "bcdefg";
  for (size_t k = 0; k < shown.size(); ++k) {
    const landmarks::Shape s = model.Shape(shown[k]);
    std::snprintf(buf, sizeof buf, "open %.2f W0, width %.2f W0", MeasureOpening(s, model.face()) / w0,
                  MeasureWidth(s) / w0);
    panel(static_cast<int>(k) + 1, s, std::string("(") + letters[k] + ") " + std::string(VisemeName(shown[k])), buf);
  }
  // The last panel: the classification (5.1 (1)-(2)).
  const cv::Rect r(3 * canvas.width(), title_px + canvas.height(), canvas.width(), canvas.height());
  cv::Mat info = sheet(r);
  const Membership mw = model.width_membership(), mt = model.thickness_membership();
  const std::vector<std::string> lines = {
      "width mu (s,m,l):", [&] { std::snprintf(buf, sizeof buf, "  %.2f %.2f %.2f", mw.small, mw.medium, mw.large); return std::string(buf); }(),
      "thickness mu (s,m,l):", [&] { std::snprintf(buf, sizeof buf, "  %.2f %.2f %.2f", mt.small, mt.medium, mt.large); return std::string(buf); }(),
      [&] { std::snprintf(buf, sizeof buf, "F width %.2f", model.width_factor()); return std::string(buf); }(),
      [&] { std::snprintf(buf, sizeof buf, "F opening %.2f", model.opening_factor()); return std::string(buf); }(),
      [&] { std::snprintf(buf, sizeof buf, "F thickness %.2f", model.thickness_factor()); return std::string(buf); }()};
  for (size_t k = 0; k < lines.size(); ++k) {
    cv::putText(info, lines[k], {10, 30 + 26 * static_cast<int>(k)}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
  }
  std::vector<uchar> png;
  Require(cv::imencode(".png", sheet, png, {cv::IMWRITE_PNG_COMPRESSION, 9}), path.string() + ": cannot encode the sheet");
  WriteFileAtomically(path, std::string(png.begin(), png.end()));
}

}  // namespace expcap::speech
