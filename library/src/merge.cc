#include "expcap/library/merge.h"

#include <map>
#include <optional>
#include <system_error>
#include <tuple>

#include "expcap/averaging/expression.h"
#include "expcap/base/error.h"
#include "expcap/library/library.h"

namespace expcap::library {
namespace {

using Identity = std::tuple<std::string, std::string, std::string, int64_t, int64_t, std::string,
                            std::string, std::string>;

Identity IdentityOf(const Entry& e) {
  const EntryProvenance& p = e.provenance;
  return {e.person,
          e.expression,
          p.video_sha256.empty() ? "input:" + p.input_sha256 : p.video_sha256,
          p.first_frame,
          p.last_frame,
          p.tracker_settings,
          p.normalization_json,
          p.neutral_rule};
}

bool SameShape(const landmarks::Shape& a, const landmarks::Shape& b) {
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    if (a[i] != b[i]) return false;
  }
  return true;
}

// "" when the values agree exactly (doubles as stored: a merged library must hold what each
// shard holds, bit for bit), else what differs first.
std::string Difference(const Entry& a, const Entry& b) {
  if (a.frame_indices != b.frame_indices) return "source frames";
  if (a.timestamps_s != b.timestamps_s) return "timestamps";
  if (a.fps != b.fps) return "fps";
  if (a.apex_index != b.apex_index) return "apex";
  if (a.provenance.neutral_frame != b.provenance.neutral_frame) return "neutral frame";
  if (!SameShape(a.neutral_in_canonical, b.neutral_in_canonical)) return "neutral face";
  if (a.displacement.size() != b.displacement.size()) return "frame count";
  for (size_t k = 0; k < a.displacement.size(); ++k) {
    if (!SameShape(a.displacement[k], b.displacement[k])) {
      return "displacement at stored frame " + std::to_string(k);
    }
  }
  return "";
}

std::string Describe(const Entry& e) {
  return "entry " + std::to_string(e.id) + " (person " + e.person + ", " + e.expression +
         ", source frames " + std::to_string(e.provenance.first_frame) + ".." +
         std::to_string(e.provenance.last_frame) + ")";
}

}  // namespace

MergeReport MergeLibraries(const std::vector<std::filesystem::path>& inputs,
                           const std::filesystem::path& into) {
  Require(!inputs.empty(), "library merge: no input library");
  std::error_code ec;
  for (const auto& in : inputs) {
    Require(std::filesystem::exists(in, ec), "library merge: " + in.string() + ": no such file");
    Require(!std::filesystem::exists(into, ec) || !std::filesystem::equivalent(in, into, ec),
            "library merge: --into " + into.string() + " is also an input");
  }
  LibraryOptions create;
  create.create_if_missing = true;
  Library target(into, create);
  MergeReport report;
  for (const auto& path : inputs) {
    LibraryContent content = Library(path, LibraryOptions{}).ReadAll();
    std::map<Identity, Entry> held;
    for (Entry& e : target.ReadAll().entries) held.emplace(IdentityOf(e), std::move(e));

    LibraryContent add;
    add.people = content.people;
    std::map<int64_t, int64_t> target_id_of;  // input entry id -> the target's entry
    for (const Entry& e : content.entries) {
      const auto it = held.find(IdentityOf(e));
      if (it == held.end()) {
        add.entries.push_back(e);
        continue;
      }
      const std::string diff = Difference(e, it->second);
      if (diff.empty()) {
        ++report.entries_duplicate;
        target_id_of[e.id] = it->second.id;
      } else {
        report.conflicts.push_back({path, Describe(e) + ": same recording and settings as " +
                                              Describe(it->second) + " of " + into.string() +
                                              ", but the " + diff + " differ; kept " +
                                              into.string() + "'s"});
      }
    }
    for (const auto& [old_id, new_id] : target.Merge(add)) target_id_of[old_id] = new_id;
    report.entries_added += static_cast<int>(add.entries.size());

    for (const StoredAverage& a : content.averages) {
      const auto existing = target.GetAverage(a.expression.name);
      if (existing) {
        if (averaging::ExpressionToJsonText(existing->expression) ==
            averaging::ExpressionToJsonText(a.expression)) {
          ++report.averages_duplicate;
        } else {
          report.conflicts.push_back(
              {path, "average '" + a.expression.name + "' differs from the one in " +
                         into.string() + "; kept " + into.string() + "'s (rebuild it with "
                         "`expcap library average` over the merged entries)"});
        }
        continue;
      }
      std::vector<std::optional<int64_t>> ids;
      for (const auto& old : a.entry_ids) {
        ids.push_back(old && target_id_of.count(*old) ? std::optional<int64_t>(target_id_of[*old])
                                                      : std::nullopt);
      }
      target.PutAverage(a.expression, ids);
      ++report.averages_added;
    }
  }
  return report;
}

}  // namespace expcap::library
