#include "expcap/library/library.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <SQLiteCpp/Database.h>
#include <SQLiteCpp/Exception.h>
#include <SQLiteCpp/Statement.h>
#include <SQLiteCpp/Transaction.h>

#include "blob.h"
#include "expcap/base/error.h"
#include "schema.h"
#include "time_util.h"

namespace expcap::library {
namespace {

using internal::DecodeDoubles;
using internal::DecodeInt64s;
using internal::DecodeShape;
using internal::DecodeShapes;
using internal::EncodeDoubles;
using internal::EncodeInt64s;
using internal::EncodeShape;
using internal::EncodeShapes;

void BindBlob(SQLite::Statement& st, int index, const std::string& bytes) {
  st.bind(index, bytes.data(), static_cast<int>(bytes.size()));
}
std::string BlobOf(const SQLite::Column& column) {
  return std::string(static_cast<const char*>(column.getBlob()),
                     static_cast<size_t>(column.getBytes()));
}

double RmsDisplacement(const landmarks::Shape& d) {
  double sum = 0.0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) sum += d[i].squaredNorm();
  return std::sqrt(sum / landmarks::kNumPoints);
}

// Runs `body` inside one BEGIN IMMEDIATE transaction; SQLite errors become expcap::Error.
template <typename Fn>
auto InTransaction(SQLite::Database& db, const std::filesystem::path& path, const char* what,
                   Fn&& body) {
  try {
    SQLite::Transaction txn(db, SQLite::TransactionBehavior::IMMEDIATE);
    if constexpr (std::is_void_v<decltype(body())>) {
      body();
      txn.commit();
    } else {
      auto result = body();
      txn.commit();
      return result;
    }
  } catch (const SQLite::Exception& e) {
    throw Error(path.string() + ": " + what + " failed: " + e.what() +
                " (the library is unchanged)");
  }
}

template <typename Fn>
auto Reading(const std::filesystem::path& path, Fn&& body) {
  try {
    return body();
  } catch (const SQLite::Exception& e) {
    throw Error(path.string() + ": reading the library failed: " + e.what());
  }
}

int64_t UpsertRecording(SQLite::Database& db, const EntryProvenance& p) {
  SQLite::Statement ins(db,
                        "INSERT INTO recordings(path, sha256, fps, width, height) VALUES(?,?,?,?,?) "
                        "ON CONFLICT(path, sha256) DO NOTHING");
  ins.bind(1, p.video);
  ins.bind(2, p.video_sha256);
  ins.bind(3, p.video_fps);
  ins.bind(4, p.video_width);
  ins.bind(5, p.video_height);
  ins.exec();
  SQLite::Statement q(db, "SELECT id FROM recordings WHERE path=? AND sha256=?");
  q.bind(1, p.video);
  q.bind(2, p.video_sha256);
  q.executeStep();
  return q.getColumn(0).getInt64();
}

int64_t UpsertTrack(SQLite::Database& db, int64_t recording_id, const EntryProvenance& p) {
  SQLite::Statement ins(db,
                        "INSERT INTO tracks(recording_id, path, sha256, tracker, tracker_settings) "
                        "VALUES(?,?,?,?,?) ON CONFLICT DO NOTHING");
  ins.bind(1, recording_id);
  ins.bind(2, p.track);
  ins.bind(3, p.track_sha256);
  ins.bind(4, p.tracker);
  ins.bind(5, p.tracker_settings);
  ins.exec();
  SQLite::Statement q(db,
                      "SELECT id FROM tracks WHERE recording_id=? AND path=? AND sha256=? AND "
                      "tracker=? AND tracker_settings=?");
  q.bind(1, recording_id);
  q.bind(2, p.track);
  q.bind(3, p.track_sha256);
  q.bind(4, p.tracker);
  q.bind(5, p.tracker_settings);
  q.executeStep();
  return q.getColumn(0).getInt64();
}

void UpsertPerson(SQLite::Database& db, const std::string& id, const std::string& notes,
                  const std::string& created_at) {
  SQLite::Statement ins(db, "INSERT INTO people(id, created_at, notes) VALUES(?,?,?) "
                            "ON CONFLICT(id) DO NOTHING");
  ins.bind(1, id);
  ins.bind(2, created_at);
  ins.bind(3, notes);
  ins.exec();
}

// Inserts an entry whose person exists; `id` 0 lets SQLite choose. Returns the id.
int64_t InsertEntry(SQLite::Database& db, const Entry& e, int64_t id) {
  const EntryProvenance& p = e.provenance;
  const int64_t recording_id = UpsertRecording(db, p);
  const int64_t track_id = UpsertTrack(db, recording_id, p);
  SQLite::Statement seg(db, "INSERT INTO segments(track_id, first_frame, apex_frame, last_frame, "
                            "neutral_frame) VALUES(?,?,?,?,?)");
  seg.bind(1, track_id);
  seg.bind(2, p.first_frame);
  seg.bind(3, p.apex_frame);
  seg.bind(4, p.last_frame);
  seg.bind(5, p.neutral_frame);
  seg.exec();
  const int64_t segment_id = db.getLastInsertRowid();
  SQLite::Statement ins(db,
      "INSERT INTO expressions(id, name, person_id, segment_id, input, input_sha256, input_kind, "
      "normalization, normalization_json, neutral_rule, fps, apex_index, frame_count, "
      "frame_indices, timestamps, neutral, displacement, expcap_version, created_at) "
      "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
  if (id > 0) {
    ins.bind(1, id);
  } else {
    ins.bind(1);
  }
  ins.bind(2, e.expression);
  ins.bind(3, e.person);
  ins.bind(4, segment_id);
  ins.bind(5, p.input);
  ins.bind(6, p.input_sha256);
  ins.bind(7, p.input_kind);
  ins.bind(8, p.normalization);
  ins.bind(9, p.normalization_json);
  ins.bind(10, p.neutral_rule);
  ins.bind(11, e.fps);
  ins.bind(12, e.apex_index);
  ins.bind(13, e.num_frames());
  const std::string frames = EncodeInt64s(e.frame_indices);
  const std::string times = EncodeDoubles(e.timestamps_s);
  const std::string neutral = EncodeShape(e.neutral_in_canonical);
  const std::string disp = EncodeShapes(e.displacement);
  BindBlob(ins, 14, frames);
  BindBlob(ins, 15, times);
  BindBlob(ins, 16, neutral);
  BindBlob(ins, 17, disp);
  ins.bind(18, p.expcap_version);
  ins.bind(19, p.created_at);
  ins.exec();
  return db.getLastInsertRowid();
}

constexpr const char* kEntrySelect =
    "SELECT e.id, e.name, e.person_id, e.input, e.input_sha256, e.input_kind, e.normalization, "
    "e.normalization_json, e.neutral_rule, e.fps, e.apex_index, e.frame_count, e.frame_indices, "
    "e.timestamps, e.neutral, e.displacement, e.expcap_version, e.created_at, s.first_frame, "
    "s.apex_frame, s.last_frame, s.neutral_frame, t.path, t.sha256, t.tracker, "
    "t.tracker_settings, r.path, r.sha256, r.fps, r.width, r.height "
    "FROM expressions e JOIN segments s ON s.id = e.segment_id JOIN tracks t ON t.id = s.track_id "
    "JOIN recordings r ON r.id = t.recording_id ";

Entry EntryFromRow(SQLite::Statement& q) {
  Entry e;
  e.id = q.getColumn(0).getInt64();
  const std::string what = "entry " + std::to_string(e.id);
  e.expression = q.getColumn(1).getString();
  e.person = q.getColumn(2).getString();
  EntryProvenance& p = e.provenance;
  p.input = q.getColumn(3).getString();
  p.input_sha256 = q.getColumn(4).getString();
  p.input_kind = q.getColumn(5).getString();
  p.normalization = q.getColumn(6).getString();
  p.normalization_json = q.getColumn(7).getString();
  p.neutral_rule = q.getColumn(8).getString();
  e.fps = q.getColumn(9).getDouble();
  e.apex_index = q.getColumn(10).getInt();
  const int64_t n = q.getColumn(11).getInt64();
  Require(n >= 1, "library: " + what + ": stored frame count " + std::to_string(n) + " (damaged)");
  const auto count = static_cast<size_t>(n);
  e.frame_indices = DecodeInt64s(BlobOf(q.getColumn(12)), count, what + " frame indices");
  e.timestamps_s = DecodeDoubles(BlobOf(q.getColumn(13)), count, what + " timestamps");
  e.neutral_in_canonical = DecodeShape(BlobOf(q.getColumn(14)), what + " neutral");
  e.displacement = DecodeShapes(BlobOf(q.getColumn(15)), count, what + " displacement");
  p.expcap_version = q.getColumn(16).getString();
  p.created_at = q.getColumn(17).getString();
  p.first_frame = q.getColumn(18).getInt64();
  p.apex_frame = q.getColumn(19).getInt64();
  p.last_frame = q.getColumn(20).getInt64();
  p.neutral_frame = q.getColumn(21).getInt64();
  p.track = q.getColumn(22).getString();
  p.track_sha256 = q.getColumn(23).getString();
  p.tracker = q.getColumn(24).getString();
  p.tracker_settings = q.getColumn(25).getString();
  p.video = q.getColumn(26).getString();
  p.video_sha256 = q.getColumn(27).getString();
  p.video_fps = q.getColumn(28).getDouble();
  p.video_width = q.getColumn(29).getInt();
  p.video_height = q.getColumn(30).getInt();
  return e;
}

std::vector<StoredAverage> ReadAverages(SQLite::Database& db, const std::string& where,
                                        const std::string& name) {
  SQLite::Statement q(db,
                      "SELECT id, name, fps, apex_index, alignment, generator, settings_json, "
                      "frame_count, neutral, mean_displacement, stddev_displacement, created_at "
                      "FROM averages " + where + " ORDER BY name");
  if (!where.empty()) q.bind(1, name);
  std::vector<StoredAverage> out;
  while (q.executeStep()) {
    StoredAverage a;
    a.id = q.getColumn(0).getInt64();
    averaging::Expression& x = a.expression;
    x.name = q.getColumn(1).getString();
    const std::string what = "average '" + x.name + "'";
    x.kind = averaging::ExpressionKind::kAverage;
    x.fps = q.getColumn(2).getDouble();
    x.apex_index = q.getColumn(3).getInt();
    x.alignment = q.getColumn(4).getString();
    x.generator = q.getColumn(5).getString();
    x.settings_json = q.getColumn(6).getString();
    const int64_t n = q.getColumn(7).getInt64();
    Require(n >= 1, "library: " + what + ": stored frame count " + std::to_string(n));
    x.neutral_in_canonical = DecodeShape(BlobOf(q.getColumn(8)), what + " neutral");
    x.mean_displacement = DecodeShapes(BlobOf(q.getColumn(9)), static_cast<size_t>(n), what + " mean");
    x.stddev_displacement = DecodeShapes(BlobOf(q.getColumn(10)), static_cast<size_t>(n), what + " stddev");
    a.created_at = q.getColumn(11).getString();
    out.push_back(std::move(a));
  }
  for (StoredAverage& a : out) {
    SQLite::Statement m(db,
                        "SELECT entry_id, person, video, video_sha256, track, track_sha256, motion, "
                        "first_frame, apex_frame, last_frame, normalization, tracker_settings, "
                        "tracker FROM average_members WHERE average_id=? ORDER BY position");
    m.bind(1, a.id);
    while (m.executeStep()) {
      averaging::Contributor c;
      if (m.getColumn(0).isNull()) {
        a.entry_ids.push_back(std::nullopt);
      } else {
        a.entry_ids.push_back(m.getColumn(0).getInt64());
      }
      c.person = m.getColumn(1).getString();
      c.video = m.getColumn(2).getString();
      c.video_sha256 = m.getColumn(3).getString();
      c.track = m.getColumn(4).getString();
      c.track_sha256 = m.getColumn(5).getString();
      c.motion = m.getColumn(6).getString();
      c.first_frame = m.getColumn(7).getInt64();
      c.apex_frame = m.getColumn(8).getInt64();
      c.last_frame = m.getColumn(9).getInt64();
      c.normalization = m.getColumn(10).getString();
      c.tracker_settings = m.getColumn(11).getString();
      c.tracker = m.getColumn(12).getString();
      a.expression.contributors.push_back(std::move(c));
    }
  }
  return out;
}

int64_t InsertAverage(SQLite::Database& db, const averaging::Expression& x,
                      std::span<const std::optional<int64_t>> entry_ids,
                      const std::string& created_at) {
  SQLite::Statement del(db, "DELETE FROM averages WHERE name=?");
  del.bind(1, x.name);
  del.exec();
  SQLite::Statement ins(db,
                        "INSERT INTO averages(name, fps, apex_index, alignment, generator, "
                        "settings_json, frame_count, neutral, mean_displacement, "
                        "stddev_displacement, created_at) VALUES(?,?,?,?,?,?,?,?,?,?,?)");
  ins.bind(1, x.name);
  ins.bind(2, x.fps);
  ins.bind(3, x.apex_index);
  ins.bind(4, x.alignment);
  ins.bind(5, x.generator);
  ins.bind(6, x.settings_json);
  ins.bind(7, x.num_frames());
  const std::string neutral = EncodeShape(x.neutral_in_canonical);
  const std::string mean = EncodeShapes(x.mean_displacement);
  const std::string stddev = EncodeShapes(x.stddev_displacement);
  BindBlob(ins, 8, neutral);
  BindBlob(ins, 9, mean);
  BindBlob(ins, 10, stddev);
  ins.bind(11, created_at);
  ins.exec();
  const int64_t average_id = db.getLastInsertRowid();
  for (size_t k = 0; k < x.contributors.size(); ++k) {
    const averaging::Contributor& c = x.contributors[k];
    SQLite::Statement m(db, "INSERT INTO average_members VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    m.bind(1, average_id);
    m.bind(2, static_cast<int64_t>(k));
    // An entry id that no longer exists becomes NULL rather than failing the foreign key.
    bool linked = false;
    if (entry_ids[k]) {
      SQLite::Statement exists(db, "SELECT 1 FROM expressions WHERE id=?");
      exists.bind(1, *entry_ids[k]);
      linked = exists.executeStep();
    }
    if (linked) {
      m.bind(3, *entry_ids[k]);
    } else {
      m.bind(3);
    }
    m.bind(4, c.person);
    m.bind(5, c.video);
    m.bind(6, c.video_sha256);
    m.bind(7, c.track);
    m.bind(8, c.track_sha256);
    m.bind(9, c.motion);
    m.bind(10, c.first_frame);
    m.bind(11, c.apex_frame);
    m.bind(12, c.last_frame);
    m.bind(13, c.normalization);
    m.bind(14, c.tracker_settings);
    m.bind(15, c.tracker);
    m.exec();
  }
  return average_id;
}

// Drops segments, tracks and recordings no entry refers to any more.
void CollectOrphans(SQLite::Database& db) {
  db.exec("DELETE FROM segments WHERE id NOT IN (SELECT segment_id FROM expressions)");
  db.exec("DELETE FROM tracks WHERE id NOT IN (SELECT track_id FROM segments)");
  db.exec("DELETE FROM recordings WHERE id NOT IN (SELECT recording_id FROM tracks)");
}

}  // namespace

void LibraryOptions::Check() const {
  Require(busy_timeout_ms >= 0, "library options: busy_timeout_ms must be >= 0, got " +
                                    std::to_string(busy_timeout_ms));
}

averaging::Contributor Entry::AsContributor() const {
  averaging::Contributor c;
  c.person = person;
  c.video = provenance.video;
  c.video_sha256 = provenance.video_sha256;
  c.track = provenance.track;
  c.track_sha256 = provenance.track_sha256;
  c.motion = provenance.input_kind == "motion" ? provenance.input : "";
  c.first_frame = provenance.first_frame;
  c.apex_frame = provenance.apex_frame;
  c.last_frame = provenance.last_frame;
  c.normalization = provenance.normalization;
  c.tracker_settings = provenance.tracker_settings;
  c.tracker = provenance.tracker;
  return c;
}

averaging::Expression Entry::AsExpression() const {
  averaging::Expression x;
  x.name = expression;
  x.kind = averaging::ExpressionKind::kPersonal;
  x.fps = fps;
  x.apex_index = apex_index;
  x.neutral_in_canonical = neutral_in_canonical;
  x.mean_displacement = displacement;
  x.stddev_displacement.assign(displacement.size(), landmarks::Shape::Zero());
  x.contributors = {AsContributor()};
  x.alignment = "none";
  x.generator = provenance.expcap_version + " library";
  x.settings_json = "{}";
  return x;
}

void Entry::Check() const {
  const std::string what = "entry '" + expression + "' of person '" + person + "'";
  Require(!expression.empty(), "library entry: the expression name is empty");
  Require(!person.empty(), "library entry: the person id is empty");
  Require(!displacement.empty(), what + ": no frames");
  Require(frame_indices.size() == displacement.size() && timestamps_s.size() == displacement.size(),
          what + ": frame indices, timestamps and displacements differ in length");
  Require(apex_index >= 0 && apex_index < num_frames(),
          what + ": apex index " + std::to_string(apex_index) + " outside 0.." +
              std::to_string(num_frames() - 1));
  Require(std::isfinite(fps) && fps > 0, what + ": fps must be > 0, got " + std::to_string(fps));
  Require(neutral_in_canonical.AllFinite(), what + ": the neutral face has non-finite points");
  for (int k = 0; k < num_frames(); ++k) {
    Require(displacement[static_cast<size_t>(k)].AllFinite() &&
                std::isfinite(timestamps_s[static_cast<size_t>(k)]),
            what + ": frame " + std::to_string(frame_indices[static_cast<size_t>(k)]) +
                " has non-finite values");
  }
}

Library::Library(const std::filesystem::path& path, const LibraryOptions& options) : path_(path) {
  options.Check();
  db_ = internal::OpenAndMigrate(path, options.create_if_missing, options.busy_timeout_ms,
                                 internal::LatestSchemaVersion());
}
Library::~Library() = default;
Library::Library(Library&&) noexcept = default;
Library& Library::operator=(Library&&) noexcept = default;

int Library::schema_version() const {
  return Reading(path_, [&] { return db_->execAndGet("PRAGMA user_version").getInt(); });
}

int64_t Library::Add(const Entry& entry) {
  entry.Check();
  Entry e = entry;
  if (e.provenance.created_at.empty()) e.provenance.created_at = internal::NowUtcIso8601();
  if (e.provenance.expcap_version.empty()) e.provenance.expcap_version = internal::ExpcapVersion();
  return InTransaction(*db_, path_, "adding an entry", [&] {
    UpsertPerson(*db_, e.person, "", e.provenance.created_at);
    return InsertEntry(*db_, e, 0);
  });
}

void Library::Remove(int64_t entry_id) {
  InTransaction(*db_, path_, "removing an entry", [&] {
    SQLite::Statement del(*db_, "DELETE FROM expressions WHERE id=?");
    del.bind(1, entry_id);
    Require(del.exec() == 1, path_.string() + ": no entry with id " + std::to_string(entry_id) +
                                 " (see `expcap library list`)");
    CollectOrphans(*db_);
  });
}

Entry Library::Get(int64_t entry_id) const {
  return Reading(path_, [&] {
    SQLite::Statement q(*db_, std::string(kEntrySelect) + "WHERE e.id=?");
    q.bind(1, entry_id);
    Require(q.executeStep(), path_.string() + ": no entry with id " + std::to_string(entry_id) +
                                 " (see `expcap library list`)");
    return EntryFromRow(q);
  });
}

std::vector<Entry> Library::Find(std::string_view expression, std::string_view person) const {
  return Reading(path_, [&] {
    SQLite::Statement q(*db_, std::string(kEntrySelect) +
                                  "WHERE (?1 = '' OR e.name = ?1) AND (?2 = '' OR e.person_id = ?2) "
                                  "ORDER BY e.id");
    q.bind(1, std::string(expression));
    q.bind(2, std::string(person));
    std::vector<Entry> out;
    while (q.executeStep()) out.push_back(EntryFromRow(q));
    return out;
  });
}

std::vector<EntrySummary> Library::List(std::string_view expression, std::string_view person) const {
  std::vector<EntrySummary> out;
  for (const Entry& e : Find(expression, person)) {
    EntrySummary s;
    s.id = e.id;
    s.expression = e.expression;
    s.person = e.person;
    s.num_frames = e.num_frames();
    s.duration_s = e.timestamps_s.back() - e.timestamps_s.front();
    for (const auto& d : e.displacement) s.peak_displacement = std::max(s.peak_displacement, RmsDisplacement(d));
    s.input = e.provenance.input;
    s.created_at = e.provenance.created_at;
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<Person> Library::People() const {
  return Reading(path_, [&] {
    SQLite::Statement q(*db_, "SELECT id, notes, created_at FROM people ORDER BY id");
    std::vector<Person> out;
    while (q.executeStep()) {
      out.push_back({q.getColumn(0).getString(), q.getColumn(1).getString(),
                     q.getColumn(2).getString()});
    }
    return out;
  });
}

int64_t Library::PutAverage(const averaging::Expression& average,
                            std::span<const std::optional<int64_t>> entry_ids) {
  average.Check();
  Require(entry_ids.size() == average.contributors.size(),
          "library: average '" + average.name + "': " + std::to_string(entry_ids.size()) +
              " entry ids for " + std::to_string(average.contributors.size()) + " contributors");
  return InTransaction(*db_, path_, "storing an average", [&] {
    return InsertAverage(*db_, average, entry_ids, internal::NowUtcIso8601());
  });
}

std::optional<StoredAverage> Library::GetAverage(std::string_view name) const {
  return Reading(path_, [&]() -> std::optional<StoredAverage> {
    auto all = ReadAverages(*db_, "WHERE name=?", std::string(name));
    if (all.empty()) return std::nullopt;
    return std::move(all.front());
  });
}

std::vector<StoredAverage> Library::Averages() const {
  return Reading(path_, [&] { return ReadAverages(*db_, "", ""); });
}

void Library::RemoveAverage(std::string_view name) {
  InTransaction(*db_, path_, "removing an average", [&] {
    SQLite::Statement del(*db_, "DELETE FROM averages WHERE name=?");
    del.bind(1, std::string(name));
    Require(del.exec() == 1, path_.string() + ": no average of expression '" + std::string(name) + "'");
  });
}

LibraryContent Library::ReadAll() const {
  // One read transaction, so the snapshot is consistent while other processes write.
  return Reading(path_, [&] {
    SQLite::Transaction txn(*db_, SQLite::TransactionBehavior::DEFERRED);
    LibraryContent c;
    c.schema_version = schema_version();
    c.people = People();
    c.entries = Find("", "");
    c.averages = Averages();
    txn.commit();
    return c;
  });
}

std::vector<std::pair<int64_t, int64_t>> Library::Merge(const LibraryContent& content) {
  for (const Entry& e : content.entries) e.Check();
  for (const StoredAverage& a : content.averages) {
    a.expression.Check();
    Require(a.entry_ids.size() == a.expression.contributors.size(),
            "library import: average '" + a.expression.name + "': entry ids and contributors differ in number");
  }
  return InTransaction(*db_, path_, "importing", [&] {
    std::vector<std::pair<int64_t, int64_t>> id_map;
    std::map<int64_t, int64_t> new_id_of;
    for (const Person& p : content.people) UpsertPerson(*db_, p.id, p.notes, p.created_at);
    for (const Entry& e : content.entries) {
      UpsertPerson(*db_, e.person, "", e.provenance.created_at);
      bool id_free = e.id > 0;
      if (id_free) {
        SQLite::Statement q(*db_, "SELECT 1 FROM expressions WHERE id=?");
        q.bind(1, e.id);
        id_free = !q.executeStep();
      }
      const int64_t new_id = InsertEntry(*db_, e, id_free ? e.id : 0);
      new_id_of[e.id] = new_id;
      id_map.emplace_back(e.id, new_id);
    }
    for (const StoredAverage& a : content.averages) {
      std::vector<std::optional<int64_t>> ids;
      for (const auto& old : a.entry_ids) {
        if (old && new_id_of.count(*old)) {
          ids.push_back(new_id_of[*old]);
        } else {
          ids.push_back(std::nullopt);
        }
      }
      InsertAverage(*db_, a.expression, ids,
                    a.created_at.empty() ? internal::NowUtcIso8601() : a.created_at);
    }
    return id_map;
  });
}

std::string Library::IntegrityCheck() const {
  return Reading(path_, [&] { return db_->execAndGet("PRAGMA integrity_check").getString(); });
}

int LatestSchemaVersion() { return internal::LatestSchemaVersion(); }

void CreateLibraryAtSchemaVersion(const std::filesystem::path& path, int version) {
  Require(!std::filesystem::exists(path), path.string() + ": already exists");
  internal::OpenAndMigrate(path, /*create=*/true, 1000, version);
}

}  // namespace expcap::library
