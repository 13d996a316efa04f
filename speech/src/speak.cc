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
#include "expcap/viz/face_drawing.h"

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
  if (hair) hair->Check();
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

// The lips filled (outer contour) and the opening between them dark, painted under the drawing's
// strokes: only pixels the line drawing left as background are coloured. The inner lips, which the
// scheme does not track, are placed for painting only: each outer lip point keeps the offset to
// the seam it had in the closed mouth (the seam dividing facing upper and lower points in
// proportion to the fitted thicknesses T_up and T_low), so the closed mouth shows no opening and
// an open one shows the opening the model added. Points in page pixels.
void PaintMouth(cv::Mat& page, const landmarks::Shape& shape, const landmarks::Shape& closed) {
  auto px = [](const Eigen::Vector2d& p) {
    return cv::Point(static_cast<int>(std::lround(p.x() * 16)), static_cast<int>(std::lround(p.y() * 16)));
  };
  cv::Mat lips(page.size(), CV_8U, cv::Scalar(0)), opening(page.size(), CV_8U, cv::Scalar(0));
  std::vector<cv::Point> outer;
  for (int k : landmarks::PartPoints(landmarks::Part::kMouth)) outer.push_back(px(shape[k]));
  cv::fillPoly(lips, std::vector<std::vector<cv::Point>>{outer}, cv::Scalar(255), cv::LINE_8, 4);
  const ClosedMouth c = FitClosedMouth(closed);
  const MouthFrame cf = c.frame, f = MouthFrameOf(shape);
  const double share = c.thickness() > 0 ? c.upper_thickness / c.thickness() : 0.5;
  constexpr std::array<int, 5> kUpper = {48, 49, 50, 51, 52}, kLower = {58, 57, 56, 55, 54};
  std::array<Eigen::Vector2d, 5> up, low;
  double gap = 0;
  for (size_t k = 0; k < 5; ++k) {
    const double yu = cf.ToMouth(closed[kUpper[k]]).y(), yl = cf.ToMouth(closed[kLower[k]]).y();
    const double seam = yu + share * (yl - yu);
    up[k] = f.ToMouth(shape[kUpper[k]]) + Eigen::Vector2d(0, seam - yu);
    low[k] = f.ToMouth(shape[kLower[k]]) + Eigen::Vector2d(0, seam - yl);
    low[k].y() = std::max(low[k].y(), up[k].y());  // lips never cross
    gap = std::max(gap, low[k].y() - up[k].y());
  }
  if (gap > 0.5) {  // the lips part by more than half a pixel somewhere
    std::vector<cv::Point> inner = {px(shape[47])};
    for (size_t k = 0; k < 5; ++k) inner.push_back(px(f.ToFace(up[k])));
    inner.push_back(px(shape[53]));
    for (size_t k = 5; k-- > 0;) inner.push_back(px(f.ToFace(low[k])));
    cv::fillPoly(opening, std::vector<std::vector<cv::Point>>{inner}, cv::Scalar(255), cv::LINE_8, 4);
  }
  const cv::Vec3b lip_colour(150, 150, 225), dark(40, 30, 70);
  for (int y = 0; y < page.rows; ++y) {
    auto* row = page.ptr<cv::Vec3b>(y);
    const uchar* l = lips.ptr<uchar>(y);
    const uchar* o = opening.ptr<uchar>(y);
    for (int x = 0; x < page.cols; ++x) {
      if (l[x] == 0 && o[x] == 0) continue;
      // Background or the strokes' antialiased edge: blend by how light the pixel is.
      const double light = std::min({row[x][0], row[x][1], row[x][2]}) / 255.0;
      const cv::Vec3b fill = o[x] != 0 ? dark : lip_colour;
      for (int ch = 0; ch < 3; ++ch) {
        row[x][ch] = cv::saturate_cast<uchar>(light * fill[ch] + (1 - light) * row[x][ch]);
      }
    }
  }
}

viz::FaceDrawingOptions DrawingOptions(const SpeechRenderOptions& render, int px) {
  viz::FaceDrawingOptions o;
  o.width_px = px;
  o.height_px = px;
  o.stroke_scale = render.line_width / 2.0;
  o.show_points = render.show_points;
  return o;
}

// One frame: the line drawing (viz::RenderFaceDrawing, the page fixed once for the utterance so
// the face does not jitter) with the mouth painted under its strokes.
cv::Mat RenderFrame(const landmarks::Shape& shape, const landmarks::Shape& closed,
                    const viz::FaceDrawingOptions& o, const landmarks::Affine2d& page_from_shape,
                    const std::optional<viz::MaskLayer>& hair) {
  viz::FaceDrawingExtras extras;
  extras.page_from_shape = page_from_shape;
  extras.hair = hair;
  cv::Mat page = viz::RenderFaceDrawing(shape, o, extras);
  PaintMouth(page, landmarks::Apply(page_from_shape, shape), landmarks::Apply(page_from_shape, closed));
  return page;
}

// The closed face with the lowest point any frame's mouth reaches added below its chin, so the
// fitted page holds every frame.
landmarks::Shape PageReference(const landmarks::Shape& closed, const std::vector<landmarks::Shape>& frames) {
  landmarks::Shape r = closed;
  for (const auto& f : frames) {
    for (int k : landmarks::PartPoints(landmarks::Part::kMouth)) {
      if (f[k].y() > r[landmarks::kChin].y()) r[landmarks::kChin] = f[k];
    }
  }
  return r;
}

}  // namespace

void WriteSpeechVideo(const Utterance& u, const std::filesystem::path& path, const SpeechRenderOptions& render,
                      const ProgressFn& progress) {
  render.Check();
  Require(!u.frames.empty(), "nothing to render: no frames");
  const viz::FaceDrawingOptions o = DrawingOptions(render, 2 * (render.face_px / 2));
  const landmarks::Affine2d page_from_shape =
      viz::FitPageFromShape(PageReference(u.closed_mouth, u.frames), o, render.hair);
  capture::VideoWriterOptions vo;
  vo.fps = u.fps;
  if (u.audio) vo.audio.sample_rate = u.audio->sample_rate;
  auto writer = capture::VideoWriter::Open(path, o.width_px, o.height_px, vo);
  if (u.audio) writer->WriteAudio(u.audio->samples);
  const auto total = static_cast<int64_t>(u.frames.size());
  for (size_t i = 0; i < u.frames.size(); ++i) {
    writer->Write(RenderFrame(u.frames[i], u.closed_mouth, o, page_from_shape, render.hair));
    ReportProgress(progress, static_cast<int64_t>(i) + 1, total);
  }
  writer->Close();
}

namespace {

const char* ClassName(const Membership& m) {
  return m.small >= m.medium && m.small >= m.large ? "small" : m.large >= m.medium ? "large" : "medium";
}
const char* LipsName(const Membership& m) {
  return m.small >= m.medium && m.small >= m.large ? "thin" : m.large >= m.medium ? "thick" : "medium";
}

// One model's cells (7 of them): the face as given, then closed, a, i, u, e, o, each labelled with its
// measured opening and width over W0; `letter` counts the cells across the sheet.
void AddMouthCells(const MouthModel& model, const viz::FaceDrawingOptions& o,
                   const std::optional<viz::MaskLayer>& hair, char* letter,
                   std::vector<cv::Mat>* frames, std::vector<std::string>* labels) {
  const std::vector<Viseme> shown = {Viseme::kClosed, Viseme::kA, Viseme::kI, Viseme::kU, Viseme::kE, Viseme::kO};
  std::vector<landmarks::Shape> shapes;
  for (Viseme v : shown) shapes.push_back(model.Shape(v));
  const landmarks::Shape closed = model.Shape(Viseme::kClosed);
  const landmarks::Affine2d page_from_shape = viz::FitPageFromShape(PageReference(closed, shapes), o, hair);
  const double w0 = model.closed().width;
  char buf[160];
  frames->push_back(RenderFrame(model.face(), closed, o, page_from_shape, hair));
  std::snprintf(buf, sizeof buf, "(%c) %s mouth, %s lips", (*letter)++, ClassName(model.width_membership()),
                LipsName(model.thickness_membership()));
  labels->push_back(buf);
  for (size_t k = 0; k < shown.size(); ++k) {
    frames->push_back(RenderFrame(shapes[k], closed, o, page_from_shape, hair));
    // (A closed mouth measures 1e-16 W0 either way: shown as 0.00, not -0.00.)
    const double open = MeasureOpening(shapes[k], model.face()) / w0;
    std::snprintf(buf, sizeof buf, "(%c) %s: open %.2f, wide %.2f", (*letter)++,
                  std::string(VisemeName(shown[k])).c_str(), std::abs(open) < 0.005 ? 0.0 : open,
                  MeasureWidth(shapes[k]) / w0);
    labels->push_back(buf);
  }
}

}  // namespace

void WriteMouthSheet(const MouthModel& model, const std::filesystem::path& path, const std::string& title,
                     const SpeechRenderOptions& render) {
  render.Check();
  std::vector<cv::Mat> frames;
  std::vector<std::string> labels;
  char letter = 'a';
  AddMouthCells(model, DrawingOptions(render, 320), render.hair, &letter, &frames, &labels);
  viz::ContactSheetOptions so;
  so.columns = 4;
  so.cell_width_px = 300;
  char buf[120];
  std::snprintf(buf, sizeof buf, ": F width %.2f, opening %.2f, thickness %.2f (open, wide: over W0)",
                model.width_factor(), model.opening_factor(), model.thickness_factor());
  so.title = title + buf;
  viz::WriteContactSheet(frames, labels, path, so);
}

void WriteMouthSheets(const std::vector<std::pair<const MouthModel*, std::string>>& models,
                      const std::filesystem::path& path, const std::string& title, int cell_px,
                      const SpeechRenderOptions& render) {
  render.Check();
  Require(!models.empty(), "mouth sheets: no face");
  Require(!render.hair, "mouth sheets: a hair layer belongs to one face, not to a sheet of several");
  Require(cell_px >= 64 && cell_px <= 1024, "mouth sheets: cell size must be in [64, 1024] px");
  std::vector<cv::Mat> frames;
  std::vector<std::string> labels;
  char letter = 'a';
  for (const auto& [model, name] : models) {
    Require(model != nullptr, "mouth sheets: no model");
    std::vector<cv::Mat> f;
    std::vector<std::string> l;
    AddMouthCells(*model, DrawingOptions(render, cell_px), std::nullopt, &letter, &f, &l);
    char buf[160];
    std::snprintf(buf, sizeof buf, "(%c) %s: F %.2f, %.2f, %.2f", letter - 7, name.c_str(), model->width_factor(),
                  model->opening_factor(), model->thickness_factor());
    l[0] = buf;
    frames.insert(frames.end(), f.begin(), f.end());
    labels.insert(labels.end(), l.begin(), l.end());
  }
  viz::ContactSheetOptions so;
  so.columns = 7;
  so.cell_width_px = cell_px;
  so.label_px = std::max(8.0, cell_px / 20.0);
  so.title = title;
  viz::WriteContactSheet(frames, labels, path, so);
}

}  // namespace expcap::speech
