// expcap: capture facial expressions from video and put them onto caricatures.
#include <cstdio>
#include <exception>
#include <new>
#include <string>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"

namespace {

// Every failure is ONE line on stderr, "expcap: error: ...": messages from libraries (dlib,
// FFmpeg, SQLite) that span several lines are joined with "; ".
void PrintError(const std::string& message) {
  std::fputs(expcap::cli::OneLineError(message).c_str(), stderr);
}

}  // namespace

int expcap::cli::Main(int argc, char** argv) {
  // Named here, so that usage lines say "expcap", not the path the program was started by.
  CLI::App app{"expcap " EXPCAP_VERSION
                   ": capture facial expressions from recorded video and put them onto caricatures",
               "expcap"};
  app.require_subcommand(1);
  // OpenCV's own warnings (e.g. imread's "can't open/read file") would be a second line beside
  // the command's one-line error that says the same.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  app.set_version_flag("--version", "expcap " EXPCAP_VERSION);
  expcap::cli::GlobalFlags flags;
  app.add_flag("-q,--quiet", flags.quiet, "No progress output on stderr");
  app.add_option("--threads", flags.threads,
                 "Threads for image processing and video decoding (0: as many as cores)")
      ->check(CLI::Range(0, 1024));
  // Applied before any subcommand callback runs (CLI11 runs this one first).
  app.parse_complete_callback([&flags] {
    if (flags.threads > 0) cv::setNumThreads(flags.threads);
  });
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
  expcap::cli::RegisterBatch(app, flags);
  expcap::cli::RegisterShapeModel(app, flags);
  expcap::cli::RegisterSpeak(app, flags);
  expcap::cli::RegisterEigenspace(app, flags);
  expcap::cli::RegisterCaricature(app, flags);
  expcap::cli::RegisterAnimate(app, flags);
  expcap::cli::RegisterCaricatureVideo(app, flags);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, then a pointer to the --help of the (sub)command that failed to parse.
    std::string command = "expcap";
    CLI::App* at = &app;
    int next_arg = 1;  // argv index after the last subcommand word parsed
    while (!at->get_subcommands().empty()) {
      at = at->get_subcommands().front();
      command += " " + at->get_name();
      while (next_arg < argc && argv[next_arg] != at->get_name()) ++next_arg;
      ++next_arg;
    }
    std::string message = e.what();
    if (message.rfind("A subcommand is required", 0) == 0) {
      // CLI11 says the same for a missing and for a mistyped subcommand: name the word and the
      // choices.
      std::string choices;
      for (const CLI::App* sub : at->get_subcommands([](CLI::App*) { return true; })) {
        choices += (choices.empty() ? "" : ", ") + sub->get_name();
      }
      while (next_arg < argc && argv[next_arg][0] == '-') ++next_arg;
      message = (next_arg < argc ? "unknown subcommand '" + std::string(argv[next_arg]) + "'"
                                 : "a subcommand is required") +
                " (" + choices + ")";
    }
    PrintError(message + " (see " + command + " --help)");
    return 2;
  } catch (const expcap::Error& e) {
    // A progress bar's line was finished by its destructor while the exception unwound.
    PrintError(e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    PrintError("out of memory (is an option value, e.g. --frames, far too large?)");
    return 3;
  } catch (const std::exception& e) {
    PrintError(std::string("internal error: ") + e.what());
    return 3;
  } catch (...) {
    PrintError("internal error: unknown exception");
    return 3;
  }
  return 0;
}

int main(int argc, char** argv) { return expcap::cli::Main(argc, argv); }
