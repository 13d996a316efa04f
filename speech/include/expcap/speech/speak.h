// A face saying a text (paper 5): text -> morae -> phonemes with times (from the synthesised audio,
// or the mora model without audio) -> mouth cues -> frames; and the files `expcap speak` writes:
// the MP4 with sound, the 59-point track, the cues (JSON like Rhubarb Lip Sync's, or TSV) and the
// sheet of the basic shapes (Fig. 4/5).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "expcap/base/progress.h"
#include "expcap/landmarks/shape.h"
#include "expcap/speech/mouth.h"
#include "expcap/speech/sequence.h"
#include "expcap/speech/synth.h"
#include "expcap/speech/text.h"
#include "expcap/speech/timing.h"
#include "expcap/viz/face_drawing.h"

namespace expcap::speech {

struct SpeakOptions {
  TextOptions text;
  MoraTimingOptions timing;   // without audio; its rate is also the synthesiser's
  SynthOptions synth;         // synth.morae_per_second is set from timing.morae_per_second
  SequenceOptions sequence;
  bool audio = true;          // false: no synthesis, mouth timing from the mora model
  double fps = 30;            // frames per second of the animation
  void Check() const;
};

struct Utterance {
  std::string text;
  Reading reading;
  std::vector<Phoneme> phonemes;      // with times: the audio's (aligned) or the mora model's
  std::vector<MouthCue> cues;         // contiguous, from 0 to duration_s
  std::optional<Synthesis> audio;     // padded with silence to duration_s
  std::vector<landmarks::Shape> frames;  // frame i at i / fps, face units (the face's own frame)
  landmarks::Shape closed_mouth;      // the face with its mouth closed (for drawing the inner lips)
  double fps = 30;
  double duration_s = 0;              // frames.size() / fps
  std::string timing_source;          // "espeak-ng" or "mora model"
};

Utterance Speak(const MouthModel& model, std::string_view text, const SpeakOptions& options = {});

// Cues as JSON, in the shape of Rhubarb Lip Sync's export: {"metadata": {...}, "mouthCues":
// [{"start", "end", "value"}]} with values rest, closed, a, i, u, e, o; plus "phonemes":
// [{"start", "end", "phoneme", "kind"}] and the reading ("kana", "romaji"). Seconds.
void WriteCuesJson(const Utterance& u, const std::filesystem::path& path, const std::string& source);
// Cues as TSV: one line per cue, "start<TAB>value", then a last line "end<TAB>rest" (Rhubarb's
// TSV); the phonemes follow as comment lines "# start<TAB>end<TAB>phoneme".
void WriteCuesTsv(const Utterance& u, const std::filesystem::path& path);
// The frames as a track CSV (all 59 points per frame, the face's pixels; landmarks/formats.h).
void WriteSpeechTrackCsv(const Utterance& u, const std::filesystem::path& path, const std::string& source);

struct SpeechRenderOptions {
  int face_px = 480;       // the face's larger side on the canvas, pixels
  double line_width = 2.0;
  bool show_points = false;
  // The hair, in the frame of the utterance's shapes (e.g. cli's HairOnCaricature): drawn filled
  // under the lines of every frame and sheet cell (paper 3.3, Fig. 2f), and kept on the page.
  std::optional<viz::MaskLayer> hair;
  void Check() const;
};

// The frames drawn (white canvas, part contours, the lips filled, the opening between them dark),
// with the audio muxed in (AAC) when there is audio. Progress: frames written of frames.
void WriteSpeechVideo(const Utterance& u, const std::filesystem::path& path,
                      const SpeechRenderOptions& render = {}, const ProgressFn& progress = {});

// Fig. 4/5: the face as given and its six basic shapes (closed, a, i, u, e, o), labelled, in one
// PNG, with the measured opening and width of each under it.
void WriteMouthSheet(const MouthModel& model, const std::filesystem::path& path,
                     const std::string& title, const SpeechRenderOptions& render = {});
// Several faces, one row each (the face as given, then its six shapes); `names` label the rows'
// first cells (with F for width, opening, thickness). `cell_px`: each cell's width, pixels.
void WriteMouthSheets(const std::vector<std::pair<const MouthModel*, std::string>>& models,
                      const std::filesystem::path& path, const std::string& title, int cell_px = 200,
                      const SpeechRenderOptions& render = {});

}  // namespace expcap::speech
