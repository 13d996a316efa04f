// The batch manifest: one row per recording to put into the expression library (paper 6.2 averages
// many people's recordings of the same expression; a lab records dozens). CSV with a header row:
//
//   video,person,expression[,init][,neutral][,frames][,tracker_options]
//
// - video: a video file or image folder; relative paths are relative to the manifest's folder.
// - person, expression: ids as `expcap library add` takes them (letters, digits, '_', '-', '.').
// - init (optional): a first-frame points file (as `expcap track --init`); empty = auto (dlib).
// - neutral (optional): "first", "auto" or a source frame index (`expcap normalize --neutral`);
//   empty = first (as `expcap normalize` and `library add`).
// - frames (optional): "A:B", the expression's source frames (inclusive); empty = the strongest
//   segment `expcap segment` finds.
// - tracker_options (optional; the header may also say "tracker options"): extra `expcap track`
//   options separated by spaces, e.g. "--refit-every 0 --block 15". Options the batch sets
//   itself (--output, --csv, --overlay, --init, --no-autorotate) are refused.
// Fields may be quoted ("..." with "" for a quote), as spreadsheets write them. Blank lines and
// lines starting with '#' are ignored.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace expcap::batch {

struct ManifestItem {
  int line = 0;  // 1-based line of the manifest, for messages
  std::filesystem::path video;  // resolved against the manifest's folder
  std::string person, expression;
  std::optional<std::filesystem::path> init;  // nullopt: --init auto
  std::string neutral = "first";
  std::optional<std::pair<int64_t, int64_t>> frames;
  std::vector<std::string> tracker_options;
  // "<person>/<expression>/<video stem>": where the item's outputs go under OUT/, unique in a
  // manifest (two rows with the same one are refused).
  std::string OutputStem() const;
};

// Reads and checks the whole manifest before anything runs. Throws expcap::Error naming the file,
// line and field: missing header columns, unknown columns, a missing required field, a bad frame
// range, a refused tracker option, duplicate outputs. The video files themselves are checked
// when each item runs (a missing video fails that item only).
std::vector<ManifestItem> ReadManifest(const std::filesystem::path& path);

// A deterministic part of a manifest, for spreading one batch over machines: shard `index` of
// `count` holds the rows whose position (0-based, in manifest order) modulo count is index.
// Appending rows to a manifest leaves every earlier row in its shard.
struct Shard {
  int index = 0;
  int count = 1;
  void Check() const;  // 0 <= index < count
};
// "I/N" (e.g. "0/4"), as --shard takes it; throws expcap::Error for anything else.
Shard ParseShard(const std::string& text);
std::vector<ManifestItem> SelectShard(const std::vector<ManifestItem>& items, const Shard& shard);

}  // namespace expcap::batch
