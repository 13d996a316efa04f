// Registration of the expcap subcommands. Each Register* adds one subcommand to the app and sets
// its callback; the callback throws expcap::Error on failure, which main() prints as one line.
#pragma once

#include <CLI/CLI.hpp>

namespace expcap::cli {

struct GlobalFlags {
  bool quiet = false;  // no progress output on stderr
  // Threads a command may use (OpenCV's pool, FFmpeg's decoder); 0 = as many as cores. `expcap
  // batch` runs its items with 1 so that --jobs N items use N cores, not N x cores.
  int threads = 0;
};

// The whole program (main() calls it): parses argv, runs the subcommand, prints a failure as one
// line; returns the exit code. Re-entrant: `expcap batch`'s workers run each step through it.
int Main(int argc, char** argv);

void RegisterProbe(CLI::App& app, const GlobalFlags& flags);
void RegisterCompare(CLI::App& app, const GlobalFlags& flags);
void RegisterSynth(CLI::App& app, const GlobalFlags& flags);
void RegisterLibrary(CLI::App& app, const GlobalFlags& flags);
void RegisterRetarget(CLI::App& app, const GlobalFlags& flags);
void RegisterNormalize(CLI::App& app, const GlobalFlags& flags);
void RegisterSegment(CLI::App& app, const GlobalFlags& flags);
void RegisterPlot(CLI::App& app, const GlobalFlags& flags);
void RegisterLandmarks(CLI::App& app, const GlobalFlags& flags);
void RegisterTrack(CLI::App& app, const GlobalFlags& flags);
void RegisterBatch(CLI::App& app, const GlobalFlags& flags);
void RegisterShapeModel(CLI::App& app, const GlobalFlags& flags);  // shape_model_command.cc
void RegisterSpeak(CLI::App& app, const GlobalFlags& flags);
void RegisterEigenspace(CLI::App& app, const GlobalFlags& flags);   // eigenspace_command.cc
void RegisterCaricature(CLI::App& app, const GlobalFlags& flags);   // caricature_command.cc
void RegisterAnimate(CLI::App& app, const GlobalFlags& flags);      // animate_command.cc
void RegisterCaricatureVideo(CLI::App& app, const GlobalFlags& flags);  // caricature_video_command.cc

}  // namespace expcap::cli
