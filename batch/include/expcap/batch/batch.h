// Many recordings into one expression library (paper 6.2: averages over many people): for every
// manifest row, track the 59 points (6.1), normalise (6.2 step 1), find the expression segment
// and add it to the library, with the outputs of each step under OUT/<person>/<expression>/.
//
// How the work runs: `jobs` worker processes of the expcap program itself (`expcap --threads T -q
// batch-worker`, an internal command), each taking one item at a time and running its steps as
// the very command lines a user types (`track ...`, `normalize`, `segment`, `library add`) through
// the CLI's own entry point inside the worker: an item gives exactly what the same commands typed
// by hand give, a crash or an abort inside a decoder or dlib costs one item (the worker dies, the
// item is recorded as failed in the step it was running, a new worker takes the next item), and
// the program starts and the tracker's models load once per worker, not once per step. Each
// item's steps get cores / jobs threads (1 when the cores are shared out). See batch/README.md for
// the reasoning and the measured speed-up.
//
// Resumption: an item's key is the SHA-256 of its settings (manifest row, batch options, expcap
// version) and of its inputs' content (video, init file). A finished item leaves
// OUT/<stem>.item.json with that key; a later batch that finds the key unchanged and every output
// present skips the tracking, and adds the item to the library only when the library lacks it
// (matched by person, expression and the motion file's content hash). Outputs are written
// atomically, so a batch killed at any moment and started again redoes only unfinished steps.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "expcap/base/progress.h"
#include "expcap/batch/manifest.h"

namespace expcap::batch {

struct BatchOptions {
  std::filesystem::path program;  // the expcap executable that runs the steps (required)
  std::string program_version;    // "expcap 0.1.0": part of every item's key
  std::filesystem::path db;       // the library every item is added to (created if missing)
  std::filesystem::path out;      // output folder (created if missing)
  int jobs = 0;                   // items at a time; 0 = the number of cores
  bool overlay = false;           // also write OUT/<stem>.overlay.mp4
  bool autorotate = true;         // apply display-matrix rotations (capture/video_reader.h)
  int threads_per_item = 0;       // --threads given to every step; 0 = cores / running jobs
  void Check() const;             // throws expcap::Error naming the bad field
  int EffectiveJobs() const;      // jobs, or the core count when 0
  // threads_per_item, or when 0: the cores shared out among `running_jobs` (at least 1).
  int EffectiveThreads(int running_jobs) const;
};

enum class ItemStatus { kDone, kSkipped, kFailed };
const char* ItemStatusName(ItemStatus s);  // "done", "skipped", "failed"

struct ItemResult {
  ManifestItem item;
  ItemStatus status = ItemStatus::kFailed;
  std::string error;        // the failing step's one-line error ("" unless failed)
  std::string failed_step;  // "track", "normalize", ... ("" unless failed)
  std::string key;          // the resumption key (SHA-256 hex)
  // From the track (when it exists): frames, fraction tracked, mean per-frame confidence.
  int64_t frames = 0;
  double valid_fraction = 0.0, mean_confidence = 0.0;
  // The segment added to the library: source frames, apex; entry id in the library (-1: none).
  std::optional<std::pair<int64_t, int64_t>> segment;
  int64_t apex_frame = -1;
  int64_t entry_id = -1;
  double seconds = 0.0;           // wall time of this run for the item (0 when skipped)
  double original_seconds = 0.0;  // wall time when the item was last processed
  std::vector<std::string> steps_run;  // the steps this run executed ("track", ..., "add")
  // Outputs relative to OUT/ ("" when not written).
  std::string track_json, track_csv, motion, segments_json, plot, thumbnail, overlay, log;
};

struct BatchSummary {
  std::vector<ItemResult> items;  // manifest order
  int done = 0, skipped = 0, failed = 0;
  double seconds = 0.0;  // wall time of the whole batch
  int jobs = 1;
  int threads_per_item = 1;  // --threads of every step
  Shard shard;
  bool AnyFailed() const { return failed > 0; }
};

// The order RunBatch's workers take `items` in with `jobs` at a time: longest first (LPT
// scheduling, by frames x sqrt(pixels) from each video's header), so the cores are not left with
// one long clip running alone at the end; unreadable items (estimated 0) last; ties and `jobs` <= 1
// keep the manifest's order. The summary always keeps the manifest's order.
std::vector<size_t> ScheduleOrder(const std::vector<ManifestItem>& items, int jobs);

// Runs `items` (typically SelectShard(ReadManifest(...))) and writes OUT/summary.json and
// OUT/summary.html (OUT/summary.shard-I-of-N.* for a shard, so shards may share OUT/). A failing
// item is recorded with its error and the others go on. Progress: items finished of items.size().
// Throws expcap::Error only for what stops every item (bad options, OUT/ or the library not
// writable).
BatchSummary RunBatch(const std::vector<ManifestItem>& items, const BatchOptions& options,
                      const Shard& shard = {}, ProgressFn progress = {});

// Runs one expcap command line in this process (argv[0] the program, then the global flags, the
// subcommand and its arguments, as main() gets them) and returns its exit code; errors are
// printed as the program prints them. The CLI gives its own entry point.
using CommandFn = std::function<int(const std::vector<std::string>& argv)>;

// The body of the internal `expcap batch-worker` that RunBatch starts `jobs` of: takes items from
// the batch (over the socket that is its stdin) one after the other until the batch closes it,
// runs each item's steps through `run_command` in this process and sends back each step's name
// as it starts and the item's result. Returns 0 at the end of the requests; throws expcap::Error
// when not started by a batch.
int RunWorker(const CommandFn& run_command);

// The summary files (written by RunBatch; exposed for tests and tools). Atomic writes.
void WriteSummaryJson(const BatchSummary& summary, const std::filesystem::path& path);
// The page refers to the items' images by paths relative to OUT/: write it into OUT/.
void WriteSummaryHtml(const BatchSummary& summary, const std::filesystem::path& path);

}  // namespace expcap::batch
