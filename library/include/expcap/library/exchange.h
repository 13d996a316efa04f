// Sharing a library without SQLite: everything it holds (people, entries with provenance,
// averages with their members) as one JSON file or a folder of CSV files. Numbers are written
// with 17 significant digits, so Import(Export(x)) reproduces every value bit for bit.
//
// JSON: {"format":"expcap-library","version":1,"schema_version":N,"scheme":"expcap59",
//        "units":"canonical","people":[...],"entries":[...],"averages":[...]}
// CSV folder: library.csv (format, version), people.csv, entries.csv (one row an entry, its
// provenance and neutral face x_0..x_58,y_0..y_58), entry_frames.csv (entry_id, frame,
// timestamp, dx_0..dx_58, dy_0..dy_58), averages.csv, average_frames.csv (mean and stddev),
// average_members.csv. RFC 4180 quoting.
#pragma once

#include <filesystem>
#include <string>

#include "expcap/library/library.h"

namespace expcap::library {

inline constexpr int kExchangeFormatVersion = 1;

enum class ExchangeFormat { kJson, kCsv };

// Writes atomically (every file through AtomicFileWriter). kCsv: `path` is a folder, created
// when missing. Throws expcap::Error.
void ExportContent(const LibraryContent& content, ExchangeFormat format,
                   const std::filesystem::path& path);
// Reads a JSON file or a CSV folder (chosen by what `path` is). Throws expcap::Error naming the
// file, line and field of anything malformed.
LibraryContent ImportContent(const std::filesystem::path& path);

std::string ContentToJsonText(const LibraryContent& content);
LibraryContent ContentFromJsonText(const std::string& text, const std::string& origin);

}  // namespace expcap::library
