// The library's SQLite schema and its migrations. Private to expcap::library.
#pragma once

#include <filesystem>
#include <memory>

#include <SQLiteCpp/Database.h>

namespace expcap::library::internal {

// PRAGMA application_id of an expcap library ("EXCP"): a foreign SQLite file is refused.
inline constexpr int kApplicationId = 0x45584350;

int LatestSchemaVersion();

// Refuses (expcap::Error, file untouched) anything that is not an expcap library or an empty
// file: a non-SQLite file, a corrupt SQLite file, a foreign SQLite database, a newer schema.
// Only reads the file. `path` must exist.
void ValidateExistingFile(const std::filesystem::path& path, int busy_timeout_ms);

// Opens `path` read-write (creating it when `create`), WAL mode, busy timeout, foreign keys on,
// and migrates it to `target_version` (LatestSchemaVersion() normally; older versions only for
// migration tests) in one BEGIN IMMEDIATE transaction. Throws expcap::Error.
std::unique_ptr<SQLite::Database> OpenAndMigrate(const std::filesystem::path& path, bool create,
                                                 int busy_timeout_ms, int target_version);

}  // namespace expcap::library::internal
