#include "schema.h"

#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <sqlite3.h>

#include <SQLiteCpp/Exception.h>
#include <SQLiteCpp/Statement.h>
#include <SQLiteCpp/Transaction.h>

#include "expcap/base/error.h"
#include "time_util.h"

namespace expcap::library::internal {
namespace {

struct Migration {
  int version;
  const char* name;
  const char* sql;
};

// Migrations are append-only: a released step is never edited, a change is a new step, so that
// every library file in the wild can be brought to the latest version. Version 1 holds the
// captured expressions and their provenance; version 2 adds averages (paper 6.2 step 2) with the
// provenance of each member; version 3 adds free-text notes on people and an index for listing.
constexpr std::array<Migration, 3> kMigrations = {{
    {1, "entries and provenance", R"sql(
CREATE TABLE people (
  id          TEXT PRIMARY KEY NOT NULL,
  created_at  TEXT NOT NULL
);
-- A recorded video, by path and SHA-256 of its content ('' when unknown).
CREATE TABLE recordings (
  id      INTEGER PRIMARY KEY,
  path    TEXT NOT NULL,
  sha256  TEXT NOT NULL,
  fps     REAL NOT NULL,
  width   INTEGER NOT NULL,
  height  INTEGER NOT NULL,
  UNIQUE (path, sha256)
);
-- A track of a recording, by path and content hash, with the tracker and its settings.
CREATE TABLE tracks (
  id                INTEGER PRIMARY KEY,
  recording_id      INTEGER NOT NULL REFERENCES recordings(id),
  path              TEXT NOT NULL,
  sha256            TEXT NOT NULL,
  tracker           TEXT NOT NULL,
  tracker_settings  TEXT NOT NULL,
  UNIQUE (recording_id, path, sha256, tracker, tracker_settings)
);
-- The frames of a track that form one expression: source frame indices, inclusive.
CREATE TABLE segments (
  id             INTEGER PRIMARY KEY,
  track_id       INTEGER NOT NULL REFERENCES tracks(id),
  first_frame    INTEGER NOT NULL,
  apex_frame     INTEGER NOT NULL,
  last_frame     INTEGER NOT NULL,
  neutral_frame  INTEGER NOT NULL
);
-- One person's expression (paper 6.3). BLOBs are little-endian: frame_indices int64 per frame,
-- timestamps float64 per frame, neutral 59 x (x, y) float64, displacement frames x 59 x (x, y)
-- float64, canonical units.
CREATE TABLE expressions (
  id                  INTEGER PRIMARY KEY,
  name                TEXT NOT NULL,
  person_id           TEXT NOT NULL REFERENCES people(id),
  segment_id          INTEGER NOT NULL REFERENCES segments(id),
  input               TEXT NOT NULL,
  input_sha256        TEXT NOT NULL,
  input_kind          TEXT NOT NULL,
  normalization       TEXT NOT NULL,
  normalization_json  TEXT NOT NULL,
  neutral_rule        TEXT NOT NULL,
  fps                 REAL NOT NULL,
  apex_index          INTEGER NOT NULL,
  frame_count         INTEGER NOT NULL,
  frame_indices       BLOB NOT NULL,
  timestamps          BLOB NOT NULL,
  neutral             BLOB NOT NULL,
  displacement        BLOB NOT NULL,
  expcap_version      TEXT NOT NULL,
  created_at          TEXT NOT NULL
);
CREATE INDEX expressions_by_name ON expressions(name);
)sql"},
    {2, "averages", R"sql(
-- An average expression (paper 6.2 steps 2-3); BLOBs as in expressions.
CREATE TABLE averages (
  id                   INTEGER PRIMARY KEY,
  name                 TEXT NOT NULL UNIQUE,
  fps                  REAL NOT NULL,
  apex_index           INTEGER NOT NULL,
  alignment            TEXT NOT NULL,
  generator            TEXT NOT NULL,
  settings_json        TEXT NOT NULL,
  frame_count          INTEGER NOT NULL,
  neutral              BLOB NOT NULL,
  mean_displacement    BLOB NOT NULL,
  stddev_displacement  BLOB NOT NULL,
  created_at           TEXT NOT NULL
);
-- Provenance of an average, copied when it is built so that it survives removal of the entry.
CREATE TABLE average_members (
  average_id        INTEGER NOT NULL REFERENCES averages(id) ON DELETE CASCADE,
  position          INTEGER NOT NULL,
  entry_id          INTEGER REFERENCES expressions(id) ON DELETE SET NULL,
  person            TEXT NOT NULL,
  video             TEXT NOT NULL,
  video_sha256      TEXT NOT NULL,
  track             TEXT NOT NULL,
  track_sha256      TEXT NOT NULL,
  motion            TEXT NOT NULL,
  first_frame       INTEGER NOT NULL,
  apex_frame        INTEGER NOT NULL,
  last_frame        INTEGER NOT NULL,
  normalization     TEXT NOT NULL,
  tracker_settings  TEXT NOT NULL,
  tracker           TEXT NOT NULL,
  PRIMARY KEY (average_id, position)
);
)sql"},
    {3, "people notes", R"sql(
ALTER TABLE people ADD COLUMN notes TEXT NOT NULL DEFAULT '';
CREATE INDEX expressions_by_person ON expressions(person_id);
)sql"},
}};

std::string ReadHeader(const std::filesystem::path& path, size_t size) {
  std::ifstream in(path, std::ios::binary);
  Require(static_cast<bool>(in), path.string() + ": cannot open the library file for reading");
  std::string header(size, '\0');
  in.read(header.data(), static_cast<std::streamsize>(size));
  header.resize(static_cast<size_t>(in.gcount()));
  return header;
}

int PragmaInt(SQLite::Database& db, const char* pragma) {
  return db.execAndGet(std::string("PRAGMA ") + pragma).getInt();
}

int CountForeignObjects(SQLite::Database& db) {
  return db.execAndGet("SELECT count(*) FROM sqlite_master WHERE name NOT LIKE 'sqlite_%'").getInt();
}

std::string Refusal(const std::filesystem::path& path, const std::string& why) {
  return path.string() + ": " + why + "; refusing to use it as an expcap library (left unchanged)";
}

}  // namespace

int LatestSchemaVersion() { return kMigrations.back().version; }

namespace {

// The checks of ValidateExistingFile on a file that has an SQLite header.
void ValidateSqliteContent(const std::filesystem::path& path, int busy_timeout_ms) {
  try {
    // The busy timeout matters: another process may be creating or writing the file right now.
    SQLite::Database db(path, SQLite::OPEN_READONLY, busy_timeout_ms);
    const int app_id = PragmaInt(db, "application_id");
    const int version = PragmaInt(db, "user_version");
    if (app_id != kApplicationId) {
      Require(app_id == 0, Refusal(path, "an SQLite database of another application (application_id " +
                                             std::to_string(app_id) + ")"));
      Require(CountForeignObjects(db) == 0,
              Refusal(path, "an SQLite database of another application (it has tables but no "
                            "expcap application_id)"));
    }
    Require(version <= LatestSchemaVersion(),
            Refusal(path, "library schema version " + std::to_string(version) +
                              " is newer than this expcap understands (" +
                              std::to_string(LatestSchemaVersion()) + "): upgrade expcap"));
    std::string check = db.execAndGet("PRAGMA quick_check(3)").getString();
    if (check != "ok") {
      // quick_check lists problems one a line; the message stays one line.
      for (char& c : check) {
        if (c == '\n' || c == '\r') c = ';';
      }
      if (check.size() > 160) check = check.substr(0, 160) + "...";
      throw Error(Refusal(path, "corrupt SQLite database (quick_check: " + check + ")"));
    }
  } catch (const SQLite::Exception& e) {
    Require(e.getErrorCode() != SQLITE_BUSY && e.getErrorCode() != SQLITE_LOCKED,
            path.string() + ": the library stayed locked by another process for longer than " +
                std::to_string(busy_timeout_ms) + " ms; try again");
    throw Error(Refusal(path, std::string("corrupt or unreadable SQLite database (") + e.what() + ")"));
  }
}

}  // namespace

void ValidateExistingFile(const std::filesystem::path& path, int busy_timeout_ms) {
  std::error_code ec;
  Require(!std::filesystem::is_directory(path, ec), Refusal(path, "is a directory"));
  const auto size = std::filesystem::file_size(path, ec);
  Require(!ec, path.string() + ": cannot read the library file (" + ec.message() + ")");
  if (size == 0) return;  // SQLite's own reading of an empty file: an empty database.
  // The 16-byte magic of every SQLite 3 database file (sqlite.org/fileformat.html, 1.3).
  static constexpr char kMagic[] = "SQLite format 3";  // + the terminating NUL: 16 bytes
  const std::string header = ReadHeader(path, 100);
  Require(header.size() >= 16 && std::memcmp(header.data(), kMagic, 16) == 0,
          Refusal(path, "not an SQLite database (no SQLite header)"));
  Require(header.size() == 100, Refusal(path, "truncated SQLite header (corrupt)"));
  // Reading a WAL-mode file creates its -wal and -shm companions; when the file is refused,
  // remove those this check created, so that a refused file is left exactly as it was.
  const std::filesystem::path wal = path.string() + "-wal", shm = path.string() + "-shm";
  const bool had_wal = std::filesystem::exists(wal, ec), had_shm = std::filesystem::exists(shm, ec);
  try {
    ValidateSqliteContent(path, busy_timeout_ms);
  } catch (const Error&) {
    if (!had_wal && std::filesystem::exists(wal, ec) && std::filesystem::file_size(wal, ec) == 0) {
      std::filesystem::remove(wal, ec);
    }
    if (!had_shm) std::filesystem::remove(shm, ec);
    throw;
  }
}

std::unique_ptr<SQLite::Database> OpenAndMigrate(const std::filesystem::path& path, bool create,
                                                 int busy_timeout_ms, int target_version) {
  Require(target_version >= 1 && target_version <= LatestSchemaVersion(),
          "library schema version " + std::to_string(target_version) + " does not exist");
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (exists) {
    ValidateExistingFile(path, busy_timeout_ms);
    // An empty file is an empty database to SQLite, but opening it for reading (list, show,
    // export) must not turn a user's stray empty file into a library; only add/import may.
    Require(create || std::filesystem::is_directory(path, ec) ||
                std::filesystem::file_size(path, ec) != 0,
            Refusal(path, "empty file (0 bytes), not a library"));
  } else {
    Require(create, path.string() + ": no such library (run `expcap library add` or `import` to "
                                    "create one)");
    const auto parent = path.parent_path();
    Require(parent.empty() || std::filesystem::is_directory(parent, ec),
            path.string() + ": cannot create the library: folder " + parent.string() +
                " does not exist");
  }
  try {
    const int flags = SQLite::OPEN_READWRITE | (create ? SQLite::OPEN_CREATE : 0);
    auto db = std::make_unique<SQLite::Database>(path, flags, busy_timeout_ms);
    // WAL: readers never block the writer and a killed writer leaves the last committed state.
    // synchronous=FULL: a commit is on disk before `add` reports success.
    // Switching a new file to WAL needs an exclusive lock, and SQLite may answer SQLITE_BUSY
    // at once, without its busy handler, while another process is creating the same library:
    // retry until the busy timeout has passed.
    std::string mode;
    const auto give_up_at =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(busy_timeout_ms);
    for (int attempt = 0;; ++attempt) {
      try {
        mode = db->execAndGet("PRAGMA journal_mode=WAL").getString();
        break;
      } catch (const SQLite::Exception& e) {
        const bool busy = e.getErrorCode() == SQLITE_BUSY || e.getErrorCode() == SQLITE_LOCKED;
        if (!busy || std::chrono::steady_clock::now() >= give_up_at) throw;
        std::this_thread::sleep_for(std::chrono::milliseconds(std::min(100, 1 << std::min(attempt, 6))));
      }
    }
    Require(mode == "wal", path.string() + ": cannot switch the library to WAL mode (got '" + mode +
                               "'); is the folder on a network file system?");
    db->exec("PRAGMA synchronous=FULL");
    db->exec("PRAGMA foreign_keys=ON");
    if (PragmaInt(*db, "user_version") >= target_version &&
        PragmaInt(*db, "application_id") == kApplicationId) {
      return db;
    }
    // Migrate under the write lock; re-check everything inside it, since another process may
    // have created or migrated the file since we looked.
    SQLite::Transaction txn(*db, SQLite::TransactionBehavior::IMMEDIATE);
    const int app_id = PragmaInt(*db, "application_id");
    int version = PragmaInt(*db, "user_version");
    if (app_id != kApplicationId) {
      Require(app_id == 0 && version == 0 && CountForeignObjects(*db) == 0,
              Refusal(path, "an SQLite database of another application"));
      db->exec("PRAGMA application_id=" + std::to_string(kApplicationId));
      db->exec("CREATE TABLE migrations (version INTEGER PRIMARY KEY, name TEXT NOT NULL, "
               "applied_at TEXT NOT NULL, expcap_version TEXT NOT NULL)");
    }
    Require(version <= LatestSchemaVersion(),
            Refusal(path, "library schema version " + std::to_string(version) + " is newer than " +
                              "this expcap understands"));
    for (const Migration& m : kMigrations) {
      if (m.version <= version || m.version > target_version) continue;
      db->exec(m.sql);
      SQLite::Statement record(*db, "INSERT INTO migrations VALUES (?, ?, ?, ?)");
      record.bind(1, m.version);
      record.bind(2, m.name);
      record.bind(3, NowUtcIso8601());
      record.bind(4, ExpcapVersion());
      record.exec();
      version = m.version;
    }
    db->exec("PRAGMA user_version=" + std::to_string(version));
    txn.commit();
    return db;
  } catch (const SQLite::Exception& e) {
    throw Error(path.string() + ": cannot open the library: " + e.what());
  }
}

}  // namespace expcap::library::internal
