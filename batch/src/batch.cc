#include "expcap/batch/batch.h"

#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <sstream>
#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/base/sha256.h"
#include "expcap/capture/image_folder_source.h"
#include "expcap/capture/image_io.h"
#include "expcap/capture/video_reader.h"
#include "expcap/landmarks/formats.h"
#include "expcap/library/library.h"
#include "expcap/viz/draw_shape.h"
#include "item_json.h"
#include "process.h"

namespace expcap::batch {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

void BatchOptions::Check() const {
  Require(!program.empty(), "batch: the expcap program to run is not set");
  Require(!db.empty(), "batch: --db is required");
  Require(!out.empty(), "batch: -o/--output folder is required");
  Require(jobs >= 0 && jobs <= 256, "batch: --jobs must be 0..256, got " + std::to_string(jobs));
  Require(threads_per_item >= 0 && threads_per_item <= 1024,
          "batch: threads per item must be 0..64, got " + std::to_string(threads_per_item));
}

namespace {
int Cores() {
  const unsigned cores = std::thread::hardware_concurrency();
  return cores == 0 ? 1 : static_cast<int>(cores);
}
}  // namespace

int BatchOptions::EffectiveJobs() const { return jobs > 0 ? jobs : Cores(); }

int BatchOptions::EffectiveThreads(int running_jobs) const {
  if (threads_per_item > 0) return threads_per_item;
  return std::max(1, Cores() / std::max(1, running_jobs));
}

const char* ItemStatusName(ItemStatus s) {
  switch (s) {
    case ItemStatus::kDone: return "done";
    case ItemStatus::kSkipped: return "skipped";
    case ItemStatus::kFailed: return "failed";
  }
  return "failed";
}

namespace {

// A step failed: its name and its one-line error.
struct StepError : Error {
  StepError(std::string step_name, const std::string& message)
      : Error(message), step(std::move(step_name)) {}
  std::string step;
};

// Content hash of an input: a file's SHA-256, or for an image folder the hash of its files'
// names and hashes (any file added, removed or changed changes it).
std::string HashInput(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return Sha256FileHex(path);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(path)) {
    if (e.is_regular_file()) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::string listing;
  for (const auto& f : files) listing += f.filename().string() + " " + Sha256FileHex(f) + "\n";
  return Sha256Hex(listing);
}

// The last "expcap: error: ..." line a step wrote to the log (the CLI prints exactly one).
std::string LastErrorLine(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.rfind("expcap: error: ", 0) == 0) last = line.substr(15);
  }
  return last;
}

std::string Relative(const fs::path& p, const fs::path& out) {
  return p.empty() ? std::string() : fs::relative(p, out).generic_string();
}

struct ItemPaths {
  fs::path dir, track_json, track_csv, motion, segments_json, plot, thumbnail, overlay, marker, log;
};

ItemPaths PathsOf(const ManifestItem& item, const BatchOptions& o) {
  ItemPaths p;
  const fs::path base = fs::absolute(o.out) / item.OutputStem();
  p.dir = base.parent_path();
  const auto with = [&](const char* suffix) { return fs::path(base.string() + suffix); };
  p.track_json = with(".track.json");
  p.track_csv = with(".track.csv");
  p.motion = with(".motion.json");
  p.segments_json = with(".segments.json");
  p.plot = with(".segments.png");
  p.thumbnail = with(".apex.jpg");
  if (o.overlay) p.overlay = with(".overlay.mp4");
  p.marker = with(".item.json");
  p.log = with(".log");
  return p;
}

// The steps of one item, run inside a worker process (RunWorker): every command in this process
// through `run_command` (the CLI's own entry point), `step_started` told each step's name before
// it starts (so that the batch can name the step a crash happened in).
class ItemRunner {
 public:
  ItemRunner(const ManifestItem& item, const BatchOptions& options, const CommandFn& run_command,
             std::function<void(const std::string&)> step_started)
      : item_(item),
        o_(options),
        p_(PathsOf(item, options)),
        run_command_(run_command),
        step_started_(std::move(step_started)) {}

  ItemResult Run() {
    r_.item = item_;
    r_.log = Relative(p_.log, fs::absolute(o_.out));
    try {
      fs::create_directories(p_.dir);
      RunSteps();
      r_.status = r_.steps_run.empty() ? ItemStatus::kSkipped : ItemStatus::kDone;
    } catch (const StepError& e) {
      r_.status = ItemStatus::kFailed;
      r_.failed_step = e.step;
      r_.error = e.what();
    } catch (const std::exception& e) {
      r_.status = ItemStatus::kFailed;
      r_.failed_step = r_.failed_step.empty() ? "prepare" : r_.failed_step;
      r_.error = e.what();
    }
    if (r_.status != ItemStatus::kSkipped) {
      r_.seconds = SecondsSoFar();
    }
    return r_;
  }

 private:
  // `name` is the step running from now on: the one a failure (or a crash) is recorded under.
  void Begin(const std::string& name) {
    r_.failed_step = name;
    step_start_ = std::chrono::steady_clock::now();
    if (step_started_) step_started_(name);
  }

  // The log's line after a step that went well: its wall time (where an item's time goes).
  void LogStepTime(const std::string& name) const {
    char line[128];
    std::snprintf(line, sizeof(line), "# %s: %.2f s\n", name.c_str(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - step_start_)
                      .count());
    std::ofstream(p_.log, std::ios::app) << line;
  }

  void RunSteps() {
    std::error_code ec;
    Require(fs::exists(item_.video, ec),
            "video " + item_.video.string() + " (manifest line " + std::to_string(item_.line) +
                "): no such file");
    if (item_.init) {
      Require(fs::is_regular_file(*item_.init, ec),
              "init points file " + item_.init->string() + ": no such file");
    }
    r_.key = Key();
    if (!ReuseOutputs()) {
      Track();
      Normalize();
      Segment();
      Thumbnail();
      WriteMarker();
    }
    AddToLibrary();
  }

  std::string Key() const {
    json k;
    k["version"] = o_.program_version;
    k["video_sha256"] = HashInput(item_.video);
    k["init_sha256"] = item_.init ? Sha256FileHex(*item_.init) : "";
    k["person"] = item_.person;
    k["expression"] = item_.expression;
    k["neutral"] = item_.neutral;
    k["frames"] = item_.frames ? json::array({item_.frames->first, item_.frames->second}) : json();
    k["tracker_options"] = item_.tracker_options;
    k["overlay"] = o_.overlay;
    k["autorotate"] = o_.autorotate;
    return Sha256Hex(k.dump());
  }

  std::vector<fs::path> Outputs() const {
    std::vector<fs::path> v = {p_.track_json, p_.track_csv, p_.motion, p_.segments_json, p_.plot,
                               p_.thumbnail};
    if (!p_.overlay.empty()) v.push_back(p_.overlay);
    return v;
  }

  // True when the marker of an earlier run has this key and every output is there.
  bool ReuseOutputs() {
    std::error_code ec;
    if (!fs::is_regular_file(p_.marker, ec)) return false;
    json m;
    try {
      std::ifstream in(p_.marker);
      m = json::parse(in);
      if (m.value("key", "") != r_.key) return false;
      for (const auto& f : Outputs()) {
        if (!fs::is_regular_file(f, ec)) return false;
      }
      r_.frames = m.at("frames").get<int64_t>();
      r_.valid_fraction = m.at("valid_fraction").get<double>();
      r_.mean_confidence = m.at("mean_confidence").get<double>();
      r_.segment = std::make_pair(m.at("segment").at(0).get<int64_t>(),
                                  m.at("segment").at(1).get<int64_t>());
      r_.apex_frame = m.at("apex_frame").get<int64_t>();
      r_.original_seconds = m.at("seconds").get<double>();
    } catch (const std::exception&) {
      return false;  // unreadable marker: redo the item
    }
    FillOutputNames();
    return true;
  }

  void FillOutputNames() {
    const fs::path out = fs::absolute(o_.out);
    r_.track_json = Relative(p_.track_json, out);
    r_.track_csv = Relative(p_.track_csv, out);
    r_.motion = Relative(p_.motion, out);
    r_.segments_json = Relative(p_.segments_json, out);
    r_.plot = Relative(p_.plot, out);
    r_.thumbnail = Relative(p_.thumbnail, out);
    r_.overlay = Relative(p_.overlay, out);
  }

  std::vector<std::string> Command(const std::string& subcommand) const {
    return {o_.program.string(), "--threads", std::to_string(o_.threads_per_item), "--quiet",
            subcommand};
  }

  // Runs one step (the expcap command line `argv`, in this process); its stdout goes to
  // `stdout_path` (the log when empty), its stderr to the log.
  void Step(const std::string& name, const std::vector<std::string>& argv,
            const fs::path& stdout_path = {}) {
    Begin(name);
    {
      std::ofstream log(p_.log, std::ios::app);
      log << "$";
      for (const auto& a : argv) log << " " << a;
      log << "\n";
    }
    const int code = RunRedirected([&] { return run_command_(argv); }, stdout_path, p_.log);
    if (code != 0) {
      std::string message = LastErrorLine(p_.log);
      if (message.empty()) {
        message = name + " failed with exit code " + std::to_string(code) + " (see " +
                  p_.log.string() + ")";
      }
      throw StepError(name, message);
    }
    LogStepTime(name);
    r_.steps_run.push_back(name);
    r_.failed_step.clear();
  }

  void Track() {
    std::vector<std::string> a = Command("track");
    a.insert(a.end(), {fs::absolute(item_.video).string(), "--init",
                       item_.init ? fs::absolute(*item_.init).string() : "auto", "-o",
                       p_.track_json.string(), "--csv", p_.track_csv.string()});
    if (!p_.overlay.empty()) a.insert(a.end(), {"--overlay", p_.overlay.string()});
    if (!o_.autorotate) a.push_back("--no-autorotate");
    a.insert(a.end(), item_.tracker_options.begin(), item_.tracker_options.end());
    Step("track", a);

    track_ = landmarks::ReadSequenceJson(p_.track_json);  // kept for the thumbnail
    const landmarks::ShapeSequence& track = *track_;
    r_.frames = static_cast<int64_t>(track.frames.size());
    int64_t valid = 0;
    double confidence = 0.0;
    for (const auto& f : track.frames) {
      valid += f.success ? 1 : 0;
      confidence += f.confidence;
    }
    r_.valid_fraction = r_.frames > 0 ? static_cast<double>(valid) / r_.frames : 0.0;
    r_.mean_confidence = r_.frames > 0 ? confidence / r_.frames : 0.0;
  }

  void Normalize() {
    // Gaps up to 0.5 s are interpolated, as `library add` does for a track (ingest.h).
    std::vector<std::string> a = Command("normalize");
    a.insert(a.end(), {p_.track_json.string(), "-o", p_.motion.string(), "--neutral",
                       item_.neutral, "--interpolate", "--max-gap", "0.5"});
    Step("normalize", a);
  }

  void Segment() {
    const fs::path temp = TemporarySiblingPath(p_.segments_json);
    std::vector<std::string> a = Command("segment");
    a.insert(a.end(), {p_.motion.string(), "--json", "--plot", p_.plot.string()});
    try {
      Step("segment", a, temp);
      json segments;
      {
        std::ifstream in(temp);
        segments = json::parse(in);
      }
      if (item_.frames) {
        r_.segment = *item_.frames;
        r_.apex_frame = (item_.frames->first + item_.frames->second) / 2;
        // The strongest found segment's apex, when it lies in the given range.
        double best = -1;
        for (const auto& s : segments) {
          const int64_t apex = s.at("apex_frame").get<int64_t>();
          if (apex >= r_.segment->first && apex <= r_.segment->second &&
              s.at("peak_magnitude").get<double>() > best) {
            best = s.at("peak_magnitude").get<double>();
            r_.apex_frame = apex;
          }
        }
      } else {
        // The strongest segment: the expression the row stands for (a take may hold a false
        // start or a blink before it).
        const json* best = nullptr;
        for (const auto& s : segments) {
          if (best == nullptr ||
              s.at("peak_magnitude").get<double>() > best->at("peak_magnitude").get<double>()) {
            best = &s;
          }
        }
        if (best == nullptr) {
          throw StepError("segment",
                          "no expression segment found in " + p_.motion.string() +
                              " (the face hardly moves; give the frames column A:B)");
        }
        r_.segment = std::make_pair(best->at("onset_frame").get<int64_t>(),
                                    best->at("offset_frame").get<int64_t>());
        r_.apex_frame = best->at("apex_frame").get<int64_t>();
      }
      fs::rename(temp, p_.segments_json);
    } catch (...) {
      std::error_code ec;
      fs::remove(temp, ec);
      throw;
    }
  }

  // "A frame of its overlay" for the summary page: the apex frame with the tracked points.
  void Thumbnail() {
    Begin("thumbnail");
    const landmarks::ShapeSequence& track = *track_;
    const landmarks::FrameRecord* apex = nullptr;
    for (const auto& f : track.frames) {
      if (f.frame_index == r_.apex_frame) apex = &f;
    }
    Require(apex != nullptr, "the track has no frame " + std::to_string(r_.apex_frame));
    capture::VideoReaderOptions vo;
    vo.threads = 1;
    vo.autorotate = o_.autorotate;
    auto source = capture::OpenFrameSource(item_.video, vo);
    capture::Frame frame;
    bool found = false;
    if (auto* reader = dynamic_cast<capture::VideoReader*>(source.get())) {
      reader->SeekTo(apex->timestamp_s);
      found = reader->Read(&frame);
    } else {
      while (source->Read(&frame)) {
        if (frame.index == apex->frame_index) {
          found = true;
          break;
        }
      }
    }
    Require(found, "cannot read the apex frame " + std::to_string(r_.apex_frame) + " of " +
                       item_.video.string());
    if (apex->success && apex->shape.AllFinite()) viz::DrawShape(frame.bgr, apex->shape);
    std::vector<uchar> jpeg;
    Require(capture::EncodeImage(".jpg", frame.bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85}),
            "cannot encode the apex frame");
    WriteFileAtomically(p_.thumbnail, std::string(jpeg.begin(), jpeg.end()));
    LogStepTime("thumbnail");
    r_.failed_step.clear();
  }

  void WriteMarker() {
    FillOutputNames();
    json m;
    m["key"] = r_.key;
    m["video"] = fs::absolute(item_.video).string();
    m["frames"] = r_.frames;
    m["valid_fraction"] = r_.valid_fraction;
    m["mean_confidence"] = r_.mean_confidence;
    m["segment"] = json::array({r_.segment->first, r_.segment->second});
    m["apex_frame"] = r_.apex_frame;
    m["seconds"] = SecondsSoFar();
    WriteFileAtomically(p_.marker, m.dump(2) + "\n");
  }

  // The entry of this item in the library: same person and expression, added from this very
  // motion file (path and content hash). -1 when absent.
  int64_t FindEntry(const std::string& motion_sha) const {
    library::LibraryOptions lo;
    library::Library lib(o_.db, lo);
    for (const library::Entry& e : lib.Find(item_.expression, item_.person)) {
      if (e.provenance.input == p_.motion.string() && e.provenance.input_sha256 == motion_sha &&
          e.provenance.first_frame == r_.segment->first &&
          e.provenance.last_frame == r_.segment->second) {
        return e.id;
      }
    }
    return -1;
  }

  void AddToLibrary() {
    Begin("add");
    const std::string motion_sha = Sha256FileHex(p_.motion);
    r_.entry_id = FindEntry(motion_sha);
    if (r_.entry_id < 0) {
      std::vector<std::string> a = Command("library");
      a.insert(a.end(), {"add", "--db", fs::absolute(o_.db).string(), "--expression",
                         item_.expression, "--person", item_.person, p_.motion.string(),
                         "--frames",
                         std::to_string(r_.segment->first) + ":" +
                             std::to_string(r_.segment->second)});
      Step("add", a);
      r_.entry_id = FindEntry(motion_sha);
      Require(r_.entry_id >= 0, "the library does not hold the entry just added");
    }
    r_.failed_step.clear();
  }

  double SecondsSoFar() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  const ManifestItem& item_;
  const BatchOptions& o_;
  ItemPaths p_;
  std::optional<landmarks::ShapeSequence> track_;  // the track, once read (Track())
  const CommandFn& run_command_;
  std::function<void(const std::string&)> step_started_;
  std::chrono::steady_clock::time_point step_start_ = std::chrono::steady_clock::now();
  ItemResult r_;
};

// One item in the worker `child` (started when null; reset when it died): the request out, the
// step names and the result back. A worker that ends without a result crashed or was killed
// during the last step it named: the item is recorded as failed there, and the next item gets a
// new worker.
ItemResult RunInWorker(const ManifestItem& item, const BatchOptions& o,
                       std::unique_ptr<ChildProcess>* child) {
  const auto start = std::chrono::steady_clock::now();
  if (!*child) {
    *child = std::make_unique<ChildProcess>(std::vector<std::string>{
        o.program.string(), "--threads", std::to_string(o.threads_per_item), "--quiet",
        "batch-worker"});
  }
  std::string step = "prepare", line;
  if ((*child)->SendLine(ItemRequestJson(item, o).dump())) {
    while ((*child)->ReadLine(&line)) {
      const json m = json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (m.is_object() && m.contains("step") && m["step"].is_string()) {
        step = m["step"].get<std::string>();
      } else if (m.is_object() && m.contains("result")) {
        return ItemResultFromJson(m["result"], item);
      }
    }
  }
  const ProcessResult pr = (*child)->Wait();
  child->reset();
  const ItemPaths p = PathsOf(item, o);
  ItemResult r;
  r.item = item;
  r.status = ItemStatus::kFailed;
  r.failed_step = step;
  r.log = Relative(p.log, fs::absolute(o.out));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string last = LastErrorLine(p.log);
  if (pr.signal != 0) {
    r.error = step + " was killed by signal " + std::to_string(pr.signal) +
              (last.empty() ? "" : " (" + last + ")");
  } else {
    r.error = "the batch worker ended during " + step + " with exit code " +
              std::to_string(pr.exit_code) + " (see " + p.log.string() + ")";
  }
  return r;
}

// Estimated work of an item, for scheduling only: frames x sqrt(pixels), from the container's
// header (a tracked frame costs about the same whatever the size, decoding grows with the pixels;
// on the 7 real clips of ../shared/data this orders the single-run times correctly). An item
// whose video cannot be opened, or whose frame count the container does not give, estimates 0 and
// runs last (a failing item fails fast). A `frames` range does not shorten the estimate: the
// whole video is tracked.
double EstimatedWork(const ManifestItem& item) {
  try {
    capture::VideoReaderOptions vo;
    vo.threads = 1;
    const auto source = capture::OpenFrameSource(item.video, vo);
    const capture::SourceInfo& info = source->info();
    double frames = static_cast<double>(info.frame_count);
    if (frames <= 0 && info.duration_s > 0 && info.fps > 0) frames = info.duration_s * info.fps;
    if (!(frames > 0)) return 0.0;
    return frames * std::sqrt(static_cast<double>(info.width) * info.height);
  } catch (const std::exception&) {
    return 0.0;
  }
}

}  // namespace

std::vector<size_t> ScheduleOrder(const std::vector<ManifestItem>& items, int jobs) {
  std::vector<size_t> order(items.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  if (jobs <= 1 || items.size() <= 1) return order;
  std::vector<double> work(items.size());
  for (size_t i = 0; i < items.size(); ++i) work[i] = EstimatedWork(items[i]);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return work[a] > work[b]; });
  return order;
}

BatchSummary RunBatch(const std::vector<ManifestItem>& items, const BatchOptions& options,
                      const Shard& shard, ProgressFn progress) {
  options.Check();
  shard.Check();
  const auto start = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directories(options.out, ec);
  Require(fs::is_directory(options.out, ec),
          "cannot create the output folder " + options.out.string());
  {
    // Created (and checked to be an expcap library) once, before items add to it in parallel.
    library::LibraryOptions lo;
    lo.create_if_missing = true;
    library::Library lib(options.db, lo);
  }
  BatchSummary summary;
  summary.jobs = std::min<int>(options.EffectiveJobs(), std::max<int>(1, items.size()));
  summary.shard = shard;
  summary.items.resize(items.size());

  // Every step of an item gets cores / jobs threads: 1 when the cores are shared out, more when
  // fewer items than cores run at a time (one item alone: the tracker's decoding ahead and its
  // second lane, as a single run).
  BatchOptions o = options;
  o.threads_per_item = options.EffectiveThreads(summary.jobs);
  summary.threads_per_item = o.threads_per_item;
  const std::vector<size_t> order = ScheduleOrder(items, summary.jobs);
  std::atomic<size_t> next{0};
  std::atomic<int64_t> finished{0};
  std::mutex progress_mutex;
  ReportProgress(progress, 0, static_cast<int64_t>(items.size()));
  const auto worker = [&] {
    std::unique_ptr<ChildProcess> child;  // this worker's process, kept from item to item
    for (size_t k = next++; k < order.size(); k = next++) {
      const size_t i = order[k];
      try {
        summary.items[i] = RunInWorker(items[i], o, &child);
      } catch (const std::exception& e) {  // the worker could not be started
        summary.items[i].item = items[i];
        summary.items[i].status = ItemStatus::kFailed;
        summary.items[i].failed_step = "prepare";
        summary.items[i].error = e.what();
      }
      const int64_t done = ++finished;
      std::lock_guard<std::mutex> lock(progress_mutex);
      ReportProgress(progress, done, static_cast<int64_t>(items.size()));
    }
    if (child) child->Wait();
  };
  std::vector<std::thread> threads;
  for (int j = 1; j < summary.jobs; ++j) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();

  for (const auto& r : summary.items) {
    summary.done += r.status == ItemStatus::kDone;
    summary.skipped += r.status == ItemStatus::kSkipped;
    summary.failed += r.status == ItemStatus::kFailed;
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string suffix = shard.count == 1 ? "" : ".shard-" + std::to_string(shard.index) +
                                                         "-of-" + std::to_string(shard.count);
  WriteSummaryJson(summary, options.out / ("summary" + suffix + ".json"));
  WriteSummaryHtml(summary, options.out / ("summary" + suffix + ".html"));
  return summary;
}

int RunWorker(const CommandFn& run_command) {
  ParentChannel channel;
  std::string line;
  while (channel.ReadLine(&line)) {
    // From this program's own batch: a malformed request is a bug, and throws.
    const json request = json::parse(line);
    const ManifestItem item = ItemFromRequestJson(request);
    const BatchOptions o = OptionsFromRequestJson(request);
    const auto step_started = [&channel](const std::string& step) {
      channel.SendLine(json{{"step", step}}.dump());
    };
    const ItemResult r = ItemRunner(item, o, run_command, step_started).Run();
    // What the item's steps freed goes back to the system, so that the next item starts from the
    // worker's models alone (a long track leaves tens of MB in malloc's free lists).
    malloc_trim(0);
    if (!channel.SendLine(json{{"result", ItemResultJson(r)}}.dump())) break;
  }
  return 0;
}

}  // namespace expcap::batch
