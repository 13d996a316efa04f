// The expression library (paper 6.2 / 6.3): people's captured expressions, normalised into the
// canonical frame, and the average expressions built from them, with the provenance of every
// value (which person, recording, track, frame range, tracker settings, expcap version, time).
//
// Storage: one embedded SQLite file (WAL mode, busy timeout, application_id "EXCP",
// PRAGMA user_version + a `migrations` table). Every change runs in one BEGIN IMMEDIATE
// transaction, so several processes may add at once and a process killed in the middle of a
// change leaves the library exactly as it was before that change. A file that is not an expcap
// library (text, corrupt SQLite, another program's database, a newer schema) is refused with an
// expcap::Error and never written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "expcap/averaging/expression.h"
#include "expcap/landmarks/shape.h"

namespace SQLite {
class Database;
}

namespace expcap::library {

struct LibraryOptions {
  // How long a change waits for another process's transaction to finish, milliseconds.
  int busy_timeout_ms = 60000;
  // Create the file when it does not exist (add, import); otherwise a missing file is an error.
  bool create_if_missing = false;
  void Check() const;  // throws expcap::Error naming the bad field
};

// Where one entry came from. Frame indices are the source video's (FrameRecord::frame_index).
struct EntryProvenance {
  std::string video;          // recorded video path as the track states it ("" if unknown)
  std::string video_sha256;   // its content hash ("" if unknown)
  double video_fps = 0.0;     // 0 if unknown
  int video_width = 0, video_height = 0;
  std::string track;          // track file the motion was computed from
  std::string track_sha256;
  std::string tracker;           // the track's generator, e.g. "expcap 0.1.0 track"
  std::string tracker_settings;  // the track's settings JSON text
  std::string input;          // the file given to `add` (a track or a motion file)
  std::string input_sha256;
  std::string input_kind;     // "track" or "motion"
  int64_t first_frame = 0, apex_frame = 0, last_frame = 0;  // segment, inclusive
  int64_t neutral_frame = 0;
  std::string normalization;       // normalize::MethodName
  std::string normalization_json;  // the normalisation options, JSON text
  std::string neutral_rule;        // normalize::NeutralRuleName
  std::string expcap_version;      // "expcap 0.1.0" that added it
  std::string created_at;          // UTC, ISO 8601
};

// One person's own expression (paper 6.3): per-frame displacements from their neutral face in
// the canonical frame (normalize/canonical.h), canonical units, onset first.
struct Entry {
  int64_t id = 0;             // assigned by the library
  std::string expression;     // "happiness", ...
  std::string person;         // person id
  double fps = 25.0;          // playback rate of the frames
  int apex_index = 0;         // index into `displacement` of the apex
  std::vector<int64_t> frame_indices;  // source frame of each stored frame
  std::vector<double> timestamps_s;    // seconds, source timestamps
  landmarks::Shape neutral_in_canonical;
  std::vector<landmarks::Shape> displacement;
  EntryProvenance provenance;

  int num_frames() const { return static_cast<int>(displacement.size()); }
  // As an averaging::Expression of kind kPersonal (zero spread, one contributor).
  averaging::Expression AsExpression() const;
  averaging::Contributor AsContributor() const;
  // Throws expcap::Error when sizes disagree, a value is not finite, or a name is empty.
  void Check() const;
};

struct Person {
  std::string id;
  std::string notes;
  std::string created_at;
};

// A stored average (paper 6.2 steps 2-3) and which entries it was built from.
struct StoredAverage {
  int64_t id = 0;
  averaging::Expression expression;  // kind kAverage, contributors = provenance
  // For each contributor, the entry it was built from; nullopt once that entry was removed.
  std::vector<std::optional<int64_t>> entry_ids;
  std::string created_at;
};

struct EntrySummary {
  int64_t id = 0;
  std::string expression, person;
  int num_frames = 0;
  double duration_s = 0.0;
  double peak_displacement = 0.0;  // largest RMS displacement over the frames, canonical units
  std::string input;
  std::string created_at;
};

// Everything a library holds, as values: what export writes and import reads.
struct LibraryContent {
  int schema_version = 0;
  std::vector<Person> people;
  std::vector<Entry> entries;
  std::vector<StoredAverage> averages;
};

class Library {
 public:
  // Opens (or, with create_if_missing, creates) the library at `path`, migrating an older schema.
  // Throws expcap::Error for anything that is not an expcap library; the file is left unchanged.
  Library(const std::filesystem::path& path, const LibraryOptions& options);
  ~Library();
  Library(Library&&) noexcept;
  Library& operator=(Library&&) noexcept;

  const std::filesystem::path& path() const { return path_; }
  int schema_version() const;

  // Adds one entry (its person is created when new) in one transaction; returns its id.
  int64_t Add(const Entry& entry);
  // Removes an entry; averages keep their provenance with entry_id unset. Throws if absent.
  void Remove(int64_t entry_id);
  // Throws expcap::Error if there is no entry `entry_id`.
  Entry Get(int64_t entry_id) const;
  // Entries whose expression / person match (empty: any), by id.
  std::vector<Entry> Find(std::string_view expression, std::string_view person) const;
  std::vector<EntrySummary> List(std::string_view expression = {},
                                 std::string_view person = {}) const;
  std::vector<Person> People() const;

  // Stores `average` as the average of its name, replacing any earlier one, in one transaction.
  // entry_ids: per contributor, the entry it came from (same length as contributors).
  int64_t PutAverage(const averaging::Expression& average,
                     std::span<const std::optional<int64_t>> entry_ids);
  std::optional<StoredAverage> GetAverage(std::string_view name) const;
  std::vector<StoredAverage> Averages() const;
  // Throws if there is no average of that name.
  void RemoveAverage(std::string_view name);

  LibraryContent ReadAll() const;
  // Adds everything in `content` in one transaction: people are merged by id; entries keep
  // their ids when free (always, into an empty library) and get new ones otherwise; averages
  // replace those of the same name, their entry ids following the entries. Returns the map
  // old id -> new id of the entries.
  std::vector<std::pair<int64_t, int64_t>> Merge(const LibraryContent& content);

  // PRAGMA integrity_check: "ok" for a sound file.
  std::string IntegrityCheck() const;

 private:
  std::filesystem::path path_;
  std::unique_ptr<SQLite::Database> db_;
};

// The schema version this build writes.
int LatestSchemaVersion();
// Creates an empty library of an older schema `version` (1..LatestSchemaVersion()), for
// migration tests and tools; opening it with Library migrates it.
void CreateLibraryAtSchemaVersion(const std::filesystem::path& path, int version);

}  // namespace expcap::library
