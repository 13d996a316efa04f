// expcap speak FACE [--space SPACE.json] [--shape K] [--arrangement K] [--part NAME=K] ...
// --text TEXT | --text-file F [--rate R] [--no-audio] -o OUT.mp4 [--csv POINTS.csv]
// [--cues CUES.json|CUES.tsv] [--sheet OUT.png]: the face is made a caricature (paper 3; the
// caricature command's flags and defaults, caricature_cli.h; --shape 1 --arrangement 1 speaks
// with the face as given, adjusted only if it breaks the drawing constraints), which then says
// Japanese text (paper 5): basic mouth shapes of its own mouth (5.1), each held to the drawing
// constraints (caricature/constraints.h), sequenced from the text and timed by the synthesised
// audio (5.2), drawn into an MP4 with the sound.
#include <cstdio>
#include <string>
#include <vector>

#include "caricature_cli.h"
#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "expcap/landmarks/formats.h"
#include "expcap/speech/population.h"
#include "expcap/speech/speak.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct SpeakArgs {
  std::string face, text, text_file, output, csv, cues, sheet, mouth_population, hair;
  double rate = speech::MoraTimingOptions{}.morae_per_second;
  double fps = speech::SpeakOptions{}.fps;
  bool no_audio = false;
  int64_t frame = -1;
  CaricatureFlags caricature;
  std::vector<double> width_weights, opening_weights, thickness_weights;
};

std::array<double, 3> Weights(const std::vector<double>& given, const std::array<double, 3>& fallback,
                              const std::string& option) {
  if (given.empty()) return fallback;
  Require(given.size() == 3, option + ": expected three weights SMALL,MEDIUM,LARGE");
  return {given[0], given[1], given[2]};
}

// 5.1 builds the shapes from FACE's mouth as closed and relaxed: an open one is said in one line.
// A 68-point .pts has the inner lips (gap over thickness); other inputs the outer contour only.
void WarnIfOpen(const FaceInput& input) {
  speech::OpenMouthCheck check;
  std::optional<std::vector<Eigen::Vector2d>> raw;
  if (LowerExtension(input.source.string()) == ".pts") {
    raw = landmarks::ReadPtsRaw(input.source);
    if (raw->size() != 68) raw.reset();
  }
  check = raw ? speech::CheckOpenMouth68(*raw) : speech::CheckOpenMouthOuter(input.shape_in_image);
  if (!check.open) return;
  std::fprintf(stderr,
               "expcap: warning: %s: the mouth is open (%s %.2f > %.2f); the shapes take it as the closed mouth, "
               "so every vowel opens further (give a face with the lips closed)\n",
               input.name.c_str(), check.inner_lips ? "inner-lip gap over lip thickness" : "outer lip height over width",
               check.value, check.threshold);
}

void RunSpeak(const SpeakArgs& args, const GlobalFlags& flags) {
  // Every output is checked before anything is written: a failure leaves files as they were.
  RequireExtension(args.output, {".mp4", ".mkv", ".mov"}, "--output", "OUT.mp4 (.mkv, .mov)");
  std::vector<std::pair<std::string, std::string>> outputs = {{"--output", args.output}};
  if (!args.csv.empty()) {
    RequireExtension(args.csv, {".csv"}, "--csv", "POINTS.csv");
    outputs.push_back({"--csv", args.csv});
  }
  if (!args.cues.empty()) {
    RequireExtension(args.cues, {".json", ".tsv"}, "--cues", "CUES.json or CUES.tsv");
    outputs.push_back({"--cues", args.cues});
  }
  if (!args.sheet.empty()) {
    RequireExtension(args.sheet, {".png"}, "--sheet", "OUT.png");
    outputs.push_back({"--sheet", args.sheet});
  }
  for (const auto& [option, path] : outputs) {
    RequireOutputFolder(path, option);
    RequireNotAnInput(path, args.face, option, "face file (FACE)");
    if (!args.text_file.empty()) RequireNotAnInput(path, args.text_file, option, "text file (--text-file)");
    if (!args.mouth_population.empty()) {
      RequireNotAnInput(path, args.mouth_population, option, "mouth population (--mouth-population)");
    }
    if (!args.hair.empty()) RequireNotAnInput(path, args.hair, option, "photograph (--hair)");
  }

  speech::SpeakOptions so;
  so.timing.morae_per_second = args.rate;
  so.audio = !args.no_audio;
  so.fps = args.fps;
  speech::MouthOptions mo;
  mo.width_weights = Weights(args.width_weights, mo.width_weights, "--width-weights");
  mo.opening_weights = Weights(args.opening_weights, mo.opening_weights, "--opening-weights");
  mo.thickness_weights = Weights(args.thickness_weights, mo.thickness_weights, "--thickness-weights");
  so.Check();
  mo.Check();
  const CaricatureMaker maker(args.caricature);
  const caricature::CaricatureOptions& co = maker.options();
  std::string text = args.text;
  if (!args.text_file.empty()) {
    try {
      text = ReadFileText(args.text_file, "a text file");
    } catch (const Error& e) {
      throw Error(std::string("--text-file ") + e.what());
    }
  }

  const FaceInput input = ReadOneFace(args.face, args.frame >= 0 ? std::optional<int64_t>(args.frame) : std::nullopt);
  const cv::Mat photo = args.hair.empty() ? cv::Mat() : ReadPhotoOrFirstFrame(args.hair, "--hair");
  const MadeCaricature made = maker.Make(input.shape_in_image, photo);
  const caricature::Caricature& c = made.caricature;
  speech::SpeechRenderOptions render;
  render.hair = made.hair_in_image;
  if (!c.adjustment.ok() && !flags.quiet) {
    std::fprintf(stderr, "expcap: warning: %s: the caricature breaks %zu drawing constraints after the adjustment\n",
                 input.name.c_str(), c.adjustment.after.size());
  }
  // 5.1 (1): the population is the caricatures at this caricature's intensity (population.h): the
  // mouth's shape intensity and the arrangement's as drawn (after any backing off), interpolated
  // in the table of --mouth-population, or of the shipped eigenspace; a --space of the user's
  // without a table of its own falls back to the faces themselves (intensity 1), which do not
  // depend on the eigenspace.
  const double drawn_mouth = 1 + c.intensity_scale * (co.ShapeIntensity(landmarks::Part::kMouth) - 1);
  const double drawn_arrangement = 1 + c.intensity_scale * (co.arrangement - 1);
  speech::MouthPopulation population;
  if (!args.mouth_population.empty()) {
    population = speech::PopulationAt(speech::LoadMouthPopulationTable(args.mouth_population), drawn_mouth,
                                      drawn_arrangement);
  } else if (args.caricature.space.empty()) {
    population = speech::PopulationAt(speech::DefaultMouthPopulationTable(), drawn_mouth, drawn_arrangement);
  } else {
    population = speech::DefaultMouthPopulation();
    if (!flags.quiet) {
      std::fprintf(stderr,
                   "expcap: warning: --space without --mouth-population: mouths classified against the %s "
                   "(make a table with `expcap eigenspace mouth-population FACES --space SPACE`)\n",
                   population.provenance.c_str());
    }
  }
  const speech::MouthModel model(c.in_image, population, mo);
  if (!flags.quiet) WarnIfOpen(input);
  const speech::Utterance u = speech::Speak(model, text, so);
  if (!u.reading.unread.empty() && !flags.quiet) {
    std::string skipped;
    for (const auto& s : u.reading.unread) skipped += (skipped.empty() ? "" : " ") + s;
    std::fprintf(stderr, "expcap: warning: not read, skipped: %s\n", skipped.c_str());
  }
  {
    ProgressBar bar("speak", flags.quiet);
    speech::WriteSpeechVideo(u, args.output, render, bar.AsCallback());
  }
  if (!args.csv.empty()) speech::WriteSpeechTrackCsv(u, args.csv, args.face);
  if (!args.cues.empty()) {
    if (LowerExtension(args.cues) == ".tsv") {
      speech::WriteCuesTsv(u, args.cues);
    } else {
      speech::WriteCuesJson(u, args.cues, args.output);
    }
  }
  if (!args.sheet.empty()) {
    speech::WriteMouthSheet(model, args.sheet, std::filesystem::path(args.face).filename().string(), render);
  }
  std::printf("said \"%s\" (%s): %zu morae, %.2f s, %zu frames at %s fps, timing from %s%s\n",
              speech::MoraeToKana(u.reading.morae).c_str(), speech::MoraeToRomaji(u.reading.morae).c_str(),
              u.reading.morae.size(), u.duration_s, u.frames.size(), FormatNumber(u.fps).c_str(),
              u.timing_source.c_str(), u.audio ? ", with sound" : ", silent");
  std::printf("mouths classified against %s: width/IOD %.3f +- %.3f, thickness/IOD %.3f +- %.3f\n",
              population.provenance.c_str(), population.width_mean, population.width_std,
              population.thickness_mean, population.thickness_std);
  std::printf("caricature shape %sx arrangement %sx%s%s; %d of 7 mouth shapes scaled back to the constraints%s%s\n",
              FormatNumber(c.intensity_scale < 1 ? 1 + c.intensity_scale * (co.shape - 1) : co.shape).c_str(),
              FormatNumber(c.intensity_scale < 1 ? 1 + c.intensity_scale * (co.arrangement - 1) : co.arrangement).c_str(),
              c.adjustment.before.empty() ? "" : ", adjusted by the merge constraints",
              c.intensity_scale < 1 ? " (backed off)" : "", model.shapes_scaled(),
              model.face_adjusted() ? ", face adjusted" : "",
              model.constraints_held() ? "" : " (the face breaks the constraints: only the mouth layout held)");
}

}  // namespace

void RegisterSpeak(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<SpeakArgs>();
  CLI::App* sub = app.add_subcommand(
      "speak", "The face says Japanese text: mouth shapes of its own mouth, timed by the synthesised audio");
  sub->add_option("face", args->face,
                  "The face: .pts, image, track CSV/JSON (--frame; default the first successful frame)")
      ->required();
  sub->add_option("--frame", args->frame, "Frame index of a track file (default: the first successful)");
  AddCaricatureFlags(sub, &args->caricature);
  CLI::Option* text = sub->add_option("--text", args->text, "Text: kana, romaji or Japanese with kanji");
  CLI::Option* file = sub->add_option("--text-file", args->text_file, "Read the text from this UTF-8 file");
  text->excludes(file);
  sub->add_option("--rate", args->rate, "Speaking rate, morae per second")->capture_default_str();
  sub->add_option("--fps", args->fps, "Frames per second of the video")->capture_default_str();
  sub->add_flag("--no-audio", args->no_audio, "No sound: mouth timing from the mora model");
  sub->add_option("--hair", args->hair,
                  "The photograph FACE's points are on (or a video: its first frame): hair from it");
  sub->add_option("-o,--output", args->output, "Output video (.mp4)")->required();
  sub->add_option("--csv", args->csv, "Also write the 59 points of every frame (track CSV)");
  sub->add_option("--cues", args->cues, "Also write the mouth cues and phonemes (.json or .tsv)");
  sub->add_option("--sheet", args->sheet, "Also draw the six basic mouth shapes (.png)");
  sub->add_option("--mouth-population", args->mouth_population,
                  "Mouth population table for --space (expcap eigenspace mouth-population)");
  sub->add_option("--width-weights", args->width_weights, "omega small,medium,large for the width (eq. 3)")
      ->delimiter(',')->expected(3);
  sub->add_option("--opening-weights", args->opening_weights, "omega small,medium,large for the opening")
      ->delimiter(',')->expected(3);
  sub->add_option("--thickness-weights", args->thickness_weights, "omega small,medium,large for the thickness")
      ->delimiter(',')->expected(3);
  sub->callback([args, &flags] {
    Require(!args->text.empty() || !args->text_file.empty(), "give the text with --text or --text-file");
    RunSpeak(*args, flags);
  });
}

}  // namespace expcap::cli
