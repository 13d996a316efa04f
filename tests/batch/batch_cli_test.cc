// `expcap batch` end to end on generated clips: items in parallel, outputs per item, a failing item
// recorded while the others go on, the exit code, resumption (a second run skips everything, a
// batch killed midway and started again ends with exactly what an uninterrupted run gives), an
// item equal to the commands typed by hand, and two shards run through GNU parallel and merged
// (`expcap library merge`) holding exactly what a single run holds.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "expcap/library/library.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap {
namespace {

namespace fs = std::filesystem;
using testing::RunCommand;

std::string Expcap() { return std::string(EXPCAP_TEST_BINARY) + " --quiet"; }
std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

// Every entry of a library as text: identity and every stored value (not ids, paths or times,
// which differ between runs that hold the same thing).
std::multiset<std::string> Contents(const fs::path& db) {
  std::multiset<std::string> out;
  for (const library::Entry& e : library::Library(db, {}).ReadAll().entries) {
    std::ostringstream s;
    s.precision(17);
    s << e.person << "|" << e.expression << "|" << e.provenance.video_sha256 << "|"
      << e.provenance.first_frame << ".." << e.provenance.last_frame << "|" << e.apex_index << "|"
      << e.provenance.tracker_settings << "|";
    for (int i = 0; i < landmarks::kNumPoints; ++i) s << e.neutral_in_canonical[i].transpose() << ";";
    for (const auto& d : e.displacement) {
      for (int i = 0; i < landmarks::kNumPoints; ++i) s << d[i].x() << "," << d[i].y() << ";";
    }
    out.insert(s.str());
  }
  return out;
}

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

class BatchCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<testing::TempDir>();
    samples::ClipOptions o;
    o.width = 200;
    o.height = 160;
    o.iod_px = 50;
    o.frames = 30;
    o.head.translation_px = 3;
    o.head.rotation_deg = 2;
    std::string manifest = "video,person,expression,init,tracker_options\n";
    int k = 0;
    for (const auto& [person, e] : std::vector<std::pair<int, samples::Expression>>{
             {0, samples::Expression::kHappiness},
             {1, samples::Expression::kHappiness},
             {1, samples::Expression::kSurprise}}) {
      o.expression = e;
      o.seed = 10 + k;
      const std::string name = "c" + std::to_string(k++);
      const auto clip =
          samples::WriteClip(samples::MakePerson(person, 5 + person, 50.0), o, Dir() / "clips", name);
      // Started from the true points, blocks alone (--refit-every 0): fast, deterministic, and
      // every frame good (the contour check's tolerance, TrackVideoOptions::contour_tolerance_iod,
      // no longer takes the sub-pixel kinks of these small mouths for folds); the
      // tracker_options column is passed through.
      manifest += "clips/" + name + ".mp4,p" + std::to_string(person) + "," +
                  std::string(samples::ExpressionName(e)) + ",clips/" + name +
                  ".truth.csv,--refit-every 0\n";
    }
    good_manifest_ = manifest;
    std::ofstream(Dir() / "clips" / "broken.mp4") << "this is not a video";
    manifest += "clips/broken.mp4,p2,anger,,\n";
    manifest += "clips/missing.mp4,p3,fear,,\n";
    std::ofstream(Dir() / "manifest.csv") << manifest;
    std::ofstream(Dir() / "good.csv") << good_manifest_;
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static fs::path Dir() { return dir_->path(); }

  static std::unique_ptr<testing::TempDir> dir_;
  static std::string good_manifest_;
};
std::unique_ptr<testing::TempDir> BatchCli::dir_;
std::string BatchCli::good_manifest_;

TEST_F(BatchCli, ParallelItemsFailuresSummaryAndResumption) {
  const fs::path out = Dir() / "out", db = Dir() / "lib.sqlite";
  const std::string cmd = Expcap() + " batch " + Q(Dir() / "manifest.csv") + " --db " + Q(db) +
                          " -o " + Q(out) + " --jobs 2";
  const auto r = RunCommand(cmd);
  // Two items fail, so the exit code says so, in one line; the others are done.
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("2 of 5 items failed"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  const auto summary = ReadJson(out / "summary.json");
  EXPECT_EQ(summary.at("done").get<int>(), 3);
  EXPECT_EQ(summary.at("failed").get<int>(), 2);
  EXPECT_EQ(summary.at("jobs").get<int>(), 2);
  const auto& items = summary.at("items");
  ASSERT_EQ(items.size(), 5u);
  std::set<int64_t> ids;
  for (int k = 0; k < 3; ++k) {
    const auto& it = items[k];
    EXPECT_EQ(it.at("status"), "done") << it.dump();
    EXPECT_EQ(it.at("frames").get<int>(), 30);
    EXPECT_DOUBLE_EQ(it.at("valid_fraction").get<double>(), 1.0);
    EXPECT_GT(it.at("mean_confidence").get<double>(), 0.3);
    EXPECT_GT(it.at("seconds").get<double>(), 0.0);
    ids.insert(it.at("entry_id").get<int64_t>());
    for (const auto& [name, rel] : it.at("outputs").items()) {
      if (name == "overlay") continue;  // not asked for
      EXPECT_TRUE(fs::is_regular_file(out / rel.get<std::string>())) << name << " " << rel;
    }
    // Segment inside the clip, apex inside the segment.
    const int64_t a = it.at("segment")[0], b = it.at("segment")[1], apex = it.at("apex_frame");
    EXPECT_LE(0, a);
    EXPECT_LT(a, apex);
    EXPECT_LE(apex, b);
    EXPECT_LT(b, 30);
  }
  EXPECT_TRUE(fs::is_regular_file(out / "p1/surprise/c2.track.json"));
  EXPECT_EQ(ids.size(), 3u);
  EXPECT_EQ(items[3].at("status"), "failed");
  EXPECT_EQ(items[3].at("failed_step"), "track");
  EXPECT_NE(items[3].at("error").get<std::string>().find("broken.mp4"), std::string::npos);
  EXPECT_EQ(items[4].at("status"), "failed");
  EXPECT_NE(items[4].at("error").get<std::string>().find("no such file"), std::string::npos);
  for (const auto& it : items) {
    EXPECT_EQ(it.at("error").get<std::string>().find('\n'), std::string::npos);
  }
  EXPECT_EQ(library::Library(db, {}).List().size(), 3u);

  // The page shows each good item's plot and apex frame, by paths that exist.
  std::ifstream html_in(out / "summary.html");
  const std::string html((std::istreambuf_iterator<char>(html_in)), {});
  for (int k = 0; k < 3; ++k) {
    for (const char* key : {"plot", "apex_frame"}) {
      const std::string rel = items[k].at("outputs").at(key);
      EXPECT_NE(html.find("src=\"" + rel + "\""), std::string::npos) << rel;
    }
  }
  EXPECT_NE(html.find("broken.mp4"), std::string::npos);

  // A second run redoes nothing that succeeded and adds nothing twice.
  const auto before = Contents(db);
  const auto again = RunCommand(cmd);
  EXPECT_NE(again.exit_code, 0);
  const auto s2 = ReadJson(out / "summary.json");
  EXPECT_EQ(s2.at("skipped").get<int>(), 3);
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(s2.at("items")[k].at("steps_run").empty());
  EXPECT_EQ(Contents(db), before);

  // An output removed: that item is redone (tracking included), still one entry for it.
  fs::remove(out / "p0/happiness/c0.segments.png");
  RunCommand(cmd);
  const auto s3 = ReadJson(out / "summary.json");
  EXPECT_EQ(s3.at("items")[0].at("status"), "done");
  EXPECT_EQ(s3.at("items")[0].at("steps_run")[0], "track");
  EXPECT_EQ(s3.at("items")[1].at("status"), "skipped");
  EXPECT_EQ(Contents(db), before);

  // The library without the entries (another --db): only the add step runs.
  const fs::path db2 = Dir() / "lib2.sqlite";
  RunCommand(Expcap() + " batch " + Q(Dir() / "good.csv") + " --db " + Q(db2) + " -o " + Q(out));
  const auto s4 = ReadJson(out / "summary.json");
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(s4.at("items")[k].at("steps_run"), nlohmann::json::array({"add"}));
  }
  EXPECT_EQ(Contents(db2), before);

  // A changed setting of one row redoes that row only.
  std::string changed = good_manifest_;
  changed.replace(changed.rfind("--refit-every 0"), 15, "--refit-every 0 --block 13");
  std::ofstream(Dir() / "changed.csv") << changed;
  RunCommand(Expcap() + " batch " + Q(Dir() / "changed.csv") + " --db " + Q(Dir() / "lib3.sqlite") +
             " -o " + Q(out));
  const auto s5 = ReadJson(out / "summary.json");
  EXPECT_EQ(s5.at("items")[0].at("steps_run"), nlohmann::json::array({"add"}));
  EXPECT_EQ(s5.at("items")[2].at("steps_run")[0], "track");
}

TEST_F(BatchCli, ItemEqualsTheCommandsTypedByHand) {
  const fs::path out = Dir() / "single", db = Dir() / "single.sqlite";
  std::ofstream(Dir() / "one.csv") << "video,person,expression,init,tracker_options\n"
                                   << "clips/c1.mp4,p1,happiness,clips/c1.truth.csv,--refit-every 0\n";
  ASSERT_EQ(RunCommand(Expcap() + " batch " + Q(Dir() / "one.csv") + " --db " + Q(db) + " -o " +
                       Q(out))
                .exit_code,
            0);
  const auto item = ReadJson(out / "summary.json").at("items")[0];
  const fs::path hand = Dir() / "hand";
  fs::create_directories(hand);
  const fs::path hdb = Dir() / "hand.sqlite";
  const std::string seg = std::to_string(item.at("segment")[0].get<int>()) + ":" +
                          std::to_string(item.at("segment")[1].get<int>());
  for (const std::string& c : {
           " track " + Q(Dir() / "clips/c1.mp4") + " --init " + Q(Dir() / "clips/c1.truth.csv") +
               " -o " + Q(hand / "t.json") + " --refit-every 0",
           " normalize " + Q(hand / "t.json") + " -o " + Q(hand / "m.json") +
               " --neutral first --interpolate",
           " library add --db " + Q(hdb) + " --expression happiness --person p1 " +
               Q(hand / "m.json") + " --frames " + seg,
       }) {
    const auto r = RunCommand(Expcap() + c);
    ASSERT_EQ(r.exit_code, 0) << c << "\n" << r.err;
  }
  EXPECT_EQ(Contents(hdb), Contents(db));
  EXPECT_EQ(Contents(db).size(), 1u);
}

TEST_F(BatchCli, KilledMidwayAndRestartedLosesNothing) {
  const fs::path reference = Dir() / "ref.sqlite";
  ASSERT_EQ(RunCommand(Expcap() + " batch " + Q(Dir() / "good.csv") + " --db " + Q(reference) +
                       " -o " + Q(Dir() / "ref") + " --jobs 1")
                .exit_code,
            0);
  const fs::path out = Dir() / "killed", db = Dir() / "killed.sqlite";
  const std::string cmd = Expcap() + " batch " + Q(Dir() / "good.csv") + " --db " + Q(db) +
                          " -o " + Q(out) + " --jobs 1";
  // SIGKILL (nothing can be cleaned up) once the first item has finished tracking.
  const auto killed = RunCommand("(" + cmd + ") & p=$!; i=0; while [ ! -e " +
                                 Q(out / "p0/happiness/c0.item.json") +
                                 " ] && [ $i -lt 600 ]; do sleep 0.05; i=$((i+1)); done; "
                                 "kill -9 $p; wait $p; echo $?");
  EXPECT_EQ(killed.out, "137\n") << "the batch finished before it was killed: " << killed.out;
  const auto r = RunCommand(cmd);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = ReadJson(out / "summary.json");
  EXPECT_EQ(s.at("failed").get<int>(), 0);
  EXPECT_EQ(s.at("items")[0].at("steps_run").size() <= 1, true);  // at most the add step again
  EXPECT_EQ(Contents(db), Contents(reference));
  EXPECT_EQ(library::Library(db, {}).IntegrityCheck(), "ok");
}

// A crash inside an item (here: its worker process killed with SIGSEGV from outside while it
// runs the first item) costs that item only: it is recorded as failed in the step it was in, with
// the signal, a new worker does the rest, and a second run redoes just that item, ending with what
// an uninterrupted run gives.
TEST_F(BatchCli, AWorkerThatCrashesCostsOneItem) {
  const fs::path reference = Dir() / "crash-ref.sqlite";
  ASSERT_EQ(RunCommand(Expcap() + " batch " + Q(Dir() / "good.csv") + " --db " + Q(reference) +
                       " -o " + Q(Dir() / "crash-ref") + " --jobs 1")
                .exit_code,
            0);
  const fs::path out = Dir() / "crash", db = Dir() / "crash.sqlite";
  const std::string cmd = Expcap() + " batch " + Q(Dir() / "good.csv") + " --db " + Q(db) +
                          " -o " + Q(out) + " --jobs 1";
  // The first item's log appears when its first step starts; the batch's only child then is the
  // worker running it. Under AddressSanitizer (the sanitizer stage) ASan's own SIGSEGV handler
  // would turn the crash into a report and exit code 1: handle_segv=0 keeps it a crash there too.
  const auto crashed = RunCommand("ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}handle_segv=0\" " +
                                  cmd + " > /dev/null 2>&1 & p=$!; i=0; while [ ! -e " +
                                  Q(out / "p0/happiness/c0.log") +
                                  " ] && [ $i -lt 600 ]; do sleep 0.02; i=$((i+1)); done; "
                                  "kill -SEGV $(ps -o pid= --ppid $p); wait $p; echo $?");
  EXPECT_EQ(crashed.out, "1\n") << "the batch should end normally, with one item failed";
  const auto s = ReadJson(out / "summary.json");
  EXPECT_EQ(s.at("failed").get<int>(), 1);
  EXPECT_EQ(s.at("done").get<int>(), 2);
  int failed_with_signal = 0;
  for (const auto& item : s.at("items")) {
    if (item.at("status") != "failed") continue;
    const std::string error = item.at("error").get<std::string>();
    EXPECT_NE(error.find("was killed by signal 11"), std::string::npos) << error;
    EXPECT_EQ(error.rfind(item.at("failed_step").get<std::string>(), 0), 0u) << item.dump();
    failed_with_signal += error.find("signal 11") != std::string::npos;
  }
  EXPECT_EQ(failed_with_signal, 1);

  const auto again = RunCommand(cmd);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const auto s2 = ReadJson(out / "summary.json");
  EXPECT_EQ(s2.at("done").get<int>(), 1);
  EXPECT_EQ(s2.at("skipped").get<int>(), 2);
  EXPECT_EQ(Contents(db), Contents(reference));
  EXPECT_EQ(library::Library(db, {}).IntegrityCheck(), "ok");
}

TEST_F(BatchCli, TwoShardsThroughGnuParallelMergeToTheSingleRun) {
  if (RunCommand("parallel --version").exit_code != 0) GTEST_SKIP() << "GNU parallel not installed";
  const fs::path single = Dir() / "whole.sqlite";
  ASSERT_EQ(RunCommand(Expcap() + " batch " + Q(Dir() / "good.csv") + " --db " + Q(single) +
                       " -o " + Q(Dir() / "whole"))
                .exit_code,
            0);
  // Both shards share one output folder, each with its own library and summary.
  const fs::path out = Dir() / "sharded";
  const auto r = RunCommand("parallel --will-cite --halt now,fail=1 " + Expcap() + " batch " +
                            Q(Dir() / "good.csv") + " --db " + Q(Dir() / "shard{}.sqlite") +
                            " -o " + Q(out) + " --jobs 1 --shard {}/2 ::: 0 1");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(out / "summary.shard-0-of-2.json"));
  EXPECT_TRUE(fs::is_regular_file(out / "summary.shard-1-of-2.html"));
  const auto s0 = Contents(Dir() / "shard0.sqlite"), s1 = Contents(Dir() / "shard1.sqlite");
  EXPECT_EQ(s0.size(), 2u);  // rows 0 and 2
  EXPECT_EQ(s1.size(), 1u);
  const fs::path merged = Dir() / "merged.sqlite";
  const auto m = RunCommand(Expcap() + " library merge " + Q(Dir() / "shard0.sqlite") + " " +
                            Q(Dir() / "shard1.sqlite") + " --into " + Q(merged));
  ASSERT_EQ(m.exit_code, 0) << m.err;
  EXPECT_EQ(Contents(merged), Contents(single));
  // Merging a shard again keeps everything once.
  const auto again = RunCommand(Expcap() + " library merge " + Q(Dir() / "shard1.sqlite") +
                                " " + Q(single) + " --into " + Q(merged));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("0 entries added"), std::string::npos) << again.out;
  EXPECT_EQ(Contents(merged), Contents(single));
}

TEST_F(BatchCli, BadArgumentsAreOneLineErrors) {
  for (const std::string& args : {
           std::string(" batch ") + Q(Dir() / "missing.csv") + " --db x.sqlite -o " + Q(Dir() / "o"),
           std::string(" batch ") + Q(Dir() / "good.csv") + " --db " + Q(Dir() / "l.sqlite") +
               " -o " + Q(Dir() / "o") + " --shard 2/2",
           std::string(" batch ") + Q(Dir() / "good.csv") + " --db " + Q(Dir() / "good.csv") +
               " -o " + Q(Dir() / "o"),
       }) {
    const auto r = RunCommand(Expcap() + args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}

}  // namespace
}  // namespace expcap
