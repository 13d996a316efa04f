// The library file under stress: a process SIGKILLed in the middle of an add, two processes
// adding at once, files that are not expcap libraries, and older schema versions.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <SQLiteCpp/Database.h>
#include <SQLiteCpp/Statement.h>
#include <gtest/gtest.h>

#include "entry_compare.h"
#include "expcap/base/error.h"
#include "expcap/library/library.h"
#include "library_test_util.h"
#include "test_support.h"

namespace expcap::library {
namespace {

using testing::DeterministicEntry;

LibraryOptions Create() {
  LibraryOptions o;
  o.create_if_missing = true;
  return o;
}

std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Entry `seed` as stored: the fields the library fills in copied from `stored`.
void ExpectIsDeterministicEntry(const Entry& stored, int seed, int frames) {
  Entry expected = DeterministicEntry(seed, frames);
  expected.id = stored.id;
  expected.provenance.created_at = stored.provenance.created_at;
  expected.provenance.expcap_version = stored.provenance.expcap_version;
  testing::ExpectEntriesEqual(stored, expected);
}

// The child adds large entries (seed = k, 1500 frames, ~1.4 MB each) forever, writing each
// committed id to the pipe; the parent kills it at a random moment after a few commits.
TEST(Robustness, KillDuringAddLeavesEveryEarlierAddIntact) {
  expcap::testing::TempDir dir;
  const auto path = dir / "lib.sqlite";
  { Library create(path, Create()); }
  constexpr int kFrames = 1500;
  std::mt19937 rng(std::random_device{}());
  size_t stored_before = 0;
  for (int round = 0; round < 3; ++round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(fds[0]);
      try {
        Library lib(path, LibraryOptions{});
        for (int k = 0;; ++k) {
          const int seed = 1000 * (round + 1) + k;
          const int64_t id = lib.Add(DeterministicEntry(seed, kFrames));
          const int64_t msg[2] = {id, seed};
          if (::write(fds[1], msg, sizeof(msg)) != sizeof(msg)) ::_exit(3);
        }
      } catch (...) {
        ::_exit(2);
      }
    }
    ::close(fds[1]);
    // Wait for two commits, then kill somewhere inside a later add.
    std::vector<std::pair<int64_t, int>> committed;
    int64_t msg[2];
    while (committed.size() < 2 && ::read(fds[0], msg, sizeof(msg)) == sizeof(msg)) {
      committed.emplace_back(msg[0], static_cast<int>(msg[1]));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 60000)(rng)));
    ASSERT_EQ(::kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the child stopped by itself, status " << status;
    while (::read(fds[0], msg, sizeof(msg)) == sizeof(msg)) committed.emplace_back(msg[0], static_cast<int>(msg[1]));
    ::close(fds[0]);
    ASSERT_GE(committed.size(), 2u);

    Library lib(path, LibraryOptions{});
    EXPECT_EQ(lib.IntegrityCheck(), "ok");
    // Every acknowledged add is there, whole; anything else there is whole too (the kill may
    // land after a commit but before its acknowledgement).
    for (const auto& [id, seed] : committed) ExpectIsDeterministicEntry(lib.Get(id), seed, kFrames);
    const auto all = lib.List();
    for (const EntrySummary& s : all) EXPECT_EQ(s.num_frames, kFrames);
    // No half-added rows: one segment per entry, no track or recording without one.
    {
      SQLite::Database raw(path, SQLite::OPEN_READONLY);
      EXPECT_EQ(raw.execAndGet("SELECT count(*) FROM segments").getInt64(),
                static_cast<int64_t>(all.size()));
      EXPECT_EQ(raw.execAndGet("SELECT count(*) FROM tracks WHERE id NOT IN (SELECT track_id FROM segments)")
                    .getInt64(), 0);
    }
    EXPECT_GE(all.size(), stored_before + committed.size());
    EXPECT_LE(all.size(), stored_before + committed.size() + 1);
    stored_before = all.size();
  }
}

// Two processes add 15 entries each to a library that neither has created yet.
TEST(Robustness, TwoConcurrentAddersBothLand) {
  expcap::testing::TempDir dir;
  const auto path = dir / "lib.sqlite";
  constexpr int kPerChild = 15;
  std::vector<pid_t> children;
  for (int c = 0; c < 2; ++c) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      try {
        Library lib(path, Create());
        for (int k = 0; k < kPerChild; ++k) lib.Add(DeterministicEntry(100 * (c + 1) + k, 40));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "child %d: %s\n", c, e.what());
        ::_exit(1);
      }
      ::_exit(0);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "an adder failed";
  }
  Library lib(path, LibraryOptions{});
  EXPECT_EQ(lib.IntegrityCheck(), "ok");
  const std::vector<Entry> all = lib.Find("", "");
  ASSERT_EQ(all.size(), 2u * kPerChild);
  std::set<int> seen_fps_keys;
  for (const Entry& e : all) {
    // The seed is recoverable from the fps (25 + 0.1 seed).
    const int seed = static_cast<int>(std::lround((e.fps - 25.0) * 10.0));
    ExpectIsDeterministicEntry(e, seed, 40);
    seen_fps_keys.insert(seed);
  }
  EXPECT_EQ(seen_fps_keys.size(), 2u * kPerChild);
}

void ExpectRefusedAndUnchanged(const std::filesystem::path& path, const std::string& why) {
  const std::string before = ReadBytes(path);
  for (bool create : {false, true}) {
    LibraryOptions o;
    o.create_if_missing = create;
    try {
      Library lib(path, o);
      ADD_FAILURE() << path << " was accepted";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
      EXPECT_NE(msg.find(why), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
    }
  }
  EXPECT_EQ(ReadBytes(path), before) << path << " was modified";
  EXPECT_FALSE(std::filesystem::exists(path.string() + "-wal"));
}

TEST(Robustness, TextFileIsRefusedAndLeftUnchanged) {
  expcap::testing::TempDir dir;
  std::ofstream(dir / "notes.txt") << "frame,timestamp\n1,2\nthis is not a database\n";
  ExpectRefusedAndUnchanged(dir / "notes.txt", "not an SQLite database");
}

TEST(Robustness, CorruptSqliteFileIsRefusedAndLeftUnchanged) {
  expcap::testing::TempDir dir;
  const auto path = dir / "lib.sqlite";
  {
    Library lib(path, Create());
    for (int k = 0; k < 4; ++k) lib.Add(DeterministicEntry(k, 200));
  }
  // Keep the header, scramble everything after the first page.
  std::string bytes = ReadBytes(path);
  ASSERT_GT(bytes.size(), 20000u);
  std::mt19937 rng(5);
  for (size_t i = 4096; i < bytes.size(); ++i) bytes[i] = static_cast<char>(rng());
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  ExpectRefusedAndUnchanged(path, "corrupt");

  // A file that is only an SQLite header is refused too.
  std::ofstream(dir / "header_only.sqlite", std::ios::binary) << bytes.substr(0, 60);
  ExpectRefusedAndUnchanged(dir / "header_only.sqlite", "corrupt");
}

TEST(Robustness, ForeignSqliteDatabaseIsRefusedAndLeftUnchanged) {
  expcap::testing::TempDir dir;
  const auto path = dir / "other.db";
  {
    SQLite::Database db(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    db.exec("CREATE TABLE contacts(name TEXT, phone TEXT); INSERT INTO contacts VALUES('a', '1')");
  }
  ExpectRefusedAndUnchanged(path, "another application");
  const auto tagged = dir / "tagged.db";
  {
    SQLite::Database db(tagged, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    db.exec("PRAGMA application_id=1234");
  }
  ExpectRefusedAndUnchanged(tagged, "application_id 1234");
}

TEST(Robustness, NewerSchemaIsRefused) {
  expcap::testing::TempDir dir;
  const auto path = dir / "lib.sqlite";
  { Library lib(path, Create()); }
  {
    SQLite::Database db(path, SQLite::OPEN_READWRITE);
    db.exec("PRAGMA user_version=" + std::to_string(LatestSchemaVersion() + 1));
  }
  try {
    Library lib(path, LibraryOptions{});
    FAIL() << "accepted a newer schema";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("upgrade expcap"), std::string::npos) << e.what();
  }
}

TEST(Robustness, MissingLibraryIsAnErrorUnlessCreating) {
  expcap::testing::TempDir dir;
  EXPECT_THROW(Library(dir / "absent.sqlite", LibraryOptions{}), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "absent.sqlite"));
  EXPECT_THROW(Library(dir / "no" / "folder.sqlite", Create()), Error);
  // An empty file is an empty database to SQLite: it becomes a library.
  std::ofstream(dir / "empty.sqlite").close();
  Library lib(dir / "empty.sqlite", Create());
  EXPECT_EQ(lib.schema_version(), LatestSchemaVersion());
}

// A version-1 library holding one entry, written as expcap 0.1 wrote it (schema 1 had no
// averages and no notes on people).
void WriteVersion1Entry(const std::filesystem::path& path) {
  SQLite::Database db(path, SQLite::OPEN_READWRITE);
  EXPECT_EQ(db.execAndGet("PRAGMA user_version").getInt(), 1);
  EXPECT_FALSE(db.tableExists("averages"));
  db.exec("INSERT INTO people(id, created_at) VALUES('old', '2026-01-01T00:00:00Z')");
  db.exec("INSERT INTO recordings VALUES(1, 'v.mp4', 'ab', 25, 320, 240)");
  db.exec("INSERT INTO tracks VALUES(1, 1, 't.csv', 'cd', 'tracker', '{}')");
  db.exec("INSERT INTO segments VALUES(1, 1, 0, 1, 1, 0)");
  SQLite::Statement ins(db, "INSERT INTO expressions VALUES(5, 'smile', 'old', 1, 't.csv', 'cd', "
                            "'track', 'triangle', '{}', 'first', 25, 1, 2, ?, ?, ?, ?, 'expcap 0.0.9', "
                            "'2026-01-01T00:00:00Z')");
  auto le64 = [](uint64_t v) {
    std::string s;
    for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
    return s;
  };
  auto dbl = [&](double d) { return le64(std::bit_cast<uint64_t>(d)); };
  const std::string frames = le64(0) + le64(1);
  const std::string times = dbl(0.0) + dbl(0.04);
  std::string neutral, disp;
  for (int i = 0; i < landmarks::kNumPoints; ++i) neutral += dbl(i) + dbl(-i);
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < landmarks::kNumPoints; ++i) disp += dbl(0.01 * k) + dbl(0.02 * k * i);
  }
  ins.bind(1, frames.data(), static_cast<int>(frames.size()));
  ins.bind(2, times.data(), static_cast<int>(times.size()));
  ins.bind(3, neutral.data(), static_cast<int>(neutral.size()));
  ins.bind(4, disp.data(), static_cast<int>(disp.size()));
  ins.exec();
}

TEST(Robustness, OlderSchemasAreMigratedKeepingTheirData) {
  for (int version = 1; version < LatestSchemaVersion(); ++version) {
    expcap::testing::TempDir dir;
    const auto path = dir / "old.sqlite";
    CreateLibraryAtSchemaVersion(path, version);
    if (version == 1) WriteVersion1Entry(path);
    {
      Library lib(path, LibraryOptions{});
      EXPECT_EQ(lib.schema_version(), LatestSchemaVersion());
      EXPECT_EQ(lib.IntegrityCheck(), "ok");
      if (version == 1) {
        const Entry e = lib.Get(5);
        EXPECT_EQ(e.person, "old");
        EXPECT_EQ(e.provenance.video, "v.mp4");
        ASSERT_EQ(e.num_frames(), 2);
        EXPECT_EQ(e.displacement[1][3].y(), 0.02 * 1 * 3);
        EXPECT_EQ(e.neutral_in_canonical[7].x(), 7.0);
        ASSERT_EQ(lib.People().size(), 1u);
        EXPECT_EQ(lib.People()[0].notes, "");
      }
      // The migrated library takes new data of every kind.
      const int64_t id = lib.Add(DeterministicEntry(1, 3));
      const Entry added = lib.Get(id);
      averaging::Expression avg = added.AsExpression();
      avg.kind = averaging::ExpressionKind::kAverage;
      lib.PutAverage(avg, std::vector<std::optional<int64_t>>{id});
      EXPECT_TRUE(lib.GetAverage(added.expression).has_value());
    }
    SQLite::Database db(path, SQLite::OPEN_READONLY);
    SQLite::Statement q(db, "SELECT version FROM migrations ORDER BY version");
    std::vector<int> versions;
    while (q.executeStep()) versions.push_back(q.getColumn(0).getInt());
    std::vector<int> expected;
    for (int v = 1; v <= LatestSchemaVersion(); ++v) expected.push_back(v);
    EXPECT_EQ(versions, expected) << "from version " << version;
  }
}

}  // namespace
}  // namespace expcap::library
