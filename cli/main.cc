// expcap: capture facial expressions from video and put them onto caricatures.
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.h"
#include "expcap/base/error.h"

int main(int argc, char** argv) {
  CLI::App app{"expcap " EXPCAP_VERSION
               ": capture facial expressions from recorded video and put them onto caricatures"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "expcap " EXPCAP_VERSION);
  expcap::cli::GlobalFlags flags;
  app.add_flag("-q,--quiet", flags.quiet, "No progress output on stderr");
  app.fallthrough();

  expcap::cli::RegisterProbe(app, flags);
  expcap::cli::RegisterCompare(app, flags);
  expcap::cli::RegisterSynth(app, flags);
  expcap::cli::RegisterLibrary(app, flags);
  expcap::cli::RegisterRetarget(app, flags);
  expcap::cli::RegisterNormalize(app, flags);
  expcap::cli::RegisterSegment(app, flags);
  expcap::cli::RegisterPlot(app, flags);
  expcap::cli::RegisterLandmarks(app, flags);
  expcap::cli::RegisterTrack(app, flags);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, then a pointer to --help.
    std::fprintf(stderr, "expcap: error: %s (see expcap --help)\n", e.what());
    return 2;
  } catch (const expcap::Error& e) {
    std::fprintf(stderr, "\nexpcap: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nexpcap: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
