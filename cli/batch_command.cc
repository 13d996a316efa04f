// expcap batch MANIFEST.csv --db LIB.sqlite -o OUT/ [--jobs N] [--shard I/N] [--overlay]
// Every manifest row tracked, normalised, segmented and added to the library (batch/batch.h),
// items in parallel, resumable; OUT/summary.json and OUT/summary.html at the end.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli_util.h"
#include "commands.h"
#include "expcap/base/error.h"
#include "expcap/batch/batch.h"
#include "expcap/batch/manifest.h"
#include "progress_bar.h"

namespace expcap::cli {
namespace {

struct BatchArgs {
  std::string manifest, db, out, shard = "0/1";
  int jobs = 0;
  bool overlay = false, no_autorotate = false;
};

void RunBatchCommand(const BatchArgs& a, const GlobalFlags& flags) {
  batch::BatchOptions o;
  // The steps run this very program, whatever PATH holds.
  std::error_code ec;
  o.program = std::filesystem::read_symlink("/proc/self/exe", ec);
  Require(!ec, "batch: cannot find the expcap program's own path (/proc/self/exe)");
  o.program_version = "expcap " EXPCAP_VERSION;
  o.db = a.db;
  o.out = a.out;
  o.jobs = a.jobs;
  o.overlay = a.overlay;
  o.autorotate = !a.no_autorotate;
  o.Check();
  RequireExtension(a.db, {".sqlite", ".db", ".sqlite3"}, "--db", "an expression library (.sqlite)");
  RequireOutputFolder(a.db, "--db");
  RequireNotAnInput(a.db, a.manifest, "--db", "manifest");
  const batch::Shard shard = batch::ParseShard(a.shard);
  const auto all = batch::ReadManifest(a.manifest);
  const auto items = batch::SelectShard(all, shard);
  CreateOutputFolder(a.out, "--output");

  batch::BatchSummary summary;
  {
    ProgressBar bar("batch", flags.quiet);
    summary = batch::RunBatch(items, o, shard, bar.AsCallback());
  }
  const std::string suffix = shard.count == 1 ? "" : ".shard-" + std::to_string(shard.index) +
                                                         "-of-" + std::to_string(shard.count);
  std::printf("batch: %zu items%s: %d done, %d skipped (unchanged), %d failed, %.1f s, %d at a "
              "time; summary %s\n",
              items.size(),
              shard.count == 1 ? "" : (" (shard " + a.shard + " of " + std::to_string(all.size()) +
                                       ")").c_str(),
              summary.done, summary.skipped, summary.failed, summary.seconds, summary.jobs,
              (std::filesystem::path(a.out) / ("summary" + suffix + ".html")).string().c_str());
  for (const auto& r : summary.items) {
    if (r.status == batch::ItemStatus::kFailed) {
      std::printf("  failed: line %d (%s/%s, %s): %s: %s\n", r.item.line, r.item.person.c_str(),
                  r.item.expression.c_str(), r.item.video.filename().string().c_str(),
                  r.failed_step.c_str(), r.error.c_str());
    }
  }
  if (summary.AnyFailed()) {
    throw Error(std::to_string(summary.failed) + " of " + std::to_string(items.size()) +
                " items failed (listed above and in the summary); the others are in " + a.db);
  }
}

// A step of a batch item, in the worker process: the command line as main() would get it.
int RunCommandLine(const std::vector<std::string>& argv) {
  std::vector<std::string> copy = argv;
  std::vector<char*> args;
  for (std::string& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  return Main(static_cast<int>(copy.size()), args.data());
}

}  // namespace

void RegisterBatch(CLI::App& app, const GlobalFlags& flags) {
  auto args = std::make_shared<BatchArgs>();
  CLI::App* cmd = app.add_subcommand(
      "batch",
      "Track, normalise, segment and add to the library every recording of a manifest "
      "(video,person,expression[,init,neutral,frames,tracker_options]); resumable");
  cmd->add_option("MANIFEST", args->manifest, "Manifest CSV (batch/include/expcap/batch/manifest.h)")
      ->required();
  cmd->add_option("--db", args->db, "Expression library to add to (created if missing)")
      ->required();
  cmd->add_option("-o,--output", args->out, "Output folder: <person>/<expression>/ per item")
      ->required();
  cmd->add_option("--jobs", args->jobs, "Items at a time (0: the number of cores)")
      ->capture_default_str();
  cmd->add_option("--shard", args->shard,
                  "Process only shard I of N (rows whose position modulo N is I)")
      ->capture_default_str();
  cmd->add_flag("--overlay", args->overlay, "Also write each item's overlay video");
  cmd->add_flag("--no-autorotate", args->no_autorotate,
                "Read the videos as stored, without applying their display rotation");
  cmd->callback([args, &flags] { RunBatchCommand(*args, flags); });

  // Internal, not a user command (hidden from --help; batch/README.md): the worker processes
  // `expcap batch` starts, which take items over the socket on their stdin.
  CLI::App* worker = app.add_subcommand("batch-worker", "Internal: a worker of expcap batch");
  worker->group("");
  worker->callback([] { batch::RunWorker(RunCommandLine); });
}

}  // namespace expcap::cli
