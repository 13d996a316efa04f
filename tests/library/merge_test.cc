// Merging libraries (library/merge.h): the same recording with the same settings is kept once,
// different recordings are all added, a conflict (same identity, different values) is reported and
// the target's entry kept, averages follow their entries, and a merged library holds exactly the
// union of its inputs.
#include "expcap/library/merge.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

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

// The identity of an entry and one of its values, as the merge sees them.
std::multiset<std::string> Fingerprints(const std::filesystem::path& db) {
  std::multiset<std::string> out;
  for (const Entry& e : Library(db, LibraryOptions{}).ReadAll().entries) {
    out.insert(e.person + "|" + e.expression + "|" + e.provenance.video_sha256 + "|" +
               std::to_string(e.provenance.first_frame) + "|" +
               std::to_string(e.displacement.back()[7].x()));
  }
  return out;
}

TEST(Merge, UnionOfDisjointLibrariesAndDuplicatesKeptOnce) {
  expcap::testing::TempDir dir;
  const auto a = dir / "a.sqlite", b = dir / "b.sqlite", all = dir / "all.sqlite",
             into = dir / "into.sqlite";
  {
    Library la(a, Create()), lb(b, Create()), lall(all, Create());
    for (int seed : {0, 1, 2}) {
      la.Add(DeterministicEntry(seed, 6));
      lall.Add(DeterministicEntry(seed, 6));
    }
    for (int seed : {3, 4}) {
      lb.Add(DeterministicEntry(seed, 6));
      lall.Add(DeterministicEntry(seed, 6));
    }
    lb.Add(DeterministicEntry(1, 6));  // also in a: the same recording added twice
  }
  const MergeReport r = MergeLibraries({a, b}, into);
  EXPECT_EQ(r.entries_added, 5);
  EXPECT_EQ(r.entries_duplicate, 1);
  EXPECT_TRUE(r.conflicts.empty());
  EXPECT_EQ(Fingerprints(into), Fingerprints(all));
  // Merging again adds nothing.
  const MergeReport again = MergeLibraries({a, b}, into);
  EXPECT_EQ(again.entries_added, 0);
  EXPECT_EQ(again.entries_duplicate, 6);
  EXPECT_EQ(Fingerprints(into), Fingerprints(all));
  // The merged entries keep their values exactly.
  const Library merged(into, LibraryOptions{});
  const auto found = merged.Find(DeterministicEntry(4, 6).expression, DeterministicEntry(4, 6).person);
  ASSERT_FALSE(found.empty());
  bool seen = false;
  for (const Entry& e : found) {
    if (e.provenance.video_sha256 != DeterministicEntry(4, 6).provenance.video_sha256) continue;
    seen = true;
    EXPECT_EQ(e.displacement.size(), 6u);
    EXPECT_EQ(e.displacement[3][10], DeterministicEntry(4, 6).displacement[3][10]);
  }
  EXPECT_TRUE(seen);
}

TEST(Merge, ConflictReportedTargetKept) {
  expcap::testing::TempDir dir;
  const auto a = dir / "a.sqlite", into = dir / "into.sqlite";
  Entry original = DeterministicEntry(2, 5);
  Entry changed = original;
  changed.displacement[2][30].x() += 1e-3;  // same recording and settings, other values
  {
    Library(into, Create()).Add(original);
    Library la(a, Create());
    la.Add(changed);
    la.Add(DeterministicEntry(3, 5));
  }
  const MergeReport r = MergeLibraries({a}, into);
  ASSERT_EQ(r.conflicts.size(), 1u);
  EXPECT_NE(r.conflicts[0].what.find("displacement at stored frame 2"), std::string::npos)
      << r.conflicts[0].what;
  EXPECT_EQ(r.entries_added, 1);
  const auto kept = Library(into, LibraryOptions{}).Find(original.expression, original.person);
  int with_sha = 0;
  for (const Entry& e : kept) {
    if (e.provenance.video_sha256 != original.provenance.video_sha256) continue;
    ++with_sha;
    EXPECT_EQ(e.displacement[2][30], original.displacement[2][30]);  // not overwritten
  }
  EXPECT_EQ(with_sha, 1);
}

TEST(Merge, AveragesFollowTheirEntries) {
  expcap::testing::TempDir dir;
  const auto a = dir / "a.sqlite", into = dir / "into.sqlite";
  Entry e0 = DeterministicEntry(0, 5), e3 = DeterministicEntry(3, 5);
  e3.expression = e0.expression;
  int64_t id0 = 0, id3 = 0;
  averaging::Expression avg;
  {
    Library la(a, Create());
    id0 = la.Add(e0);
    id3 = la.Add(e3);
    avg = la.Get(id0).AsExpression();
    avg.kind = averaging::ExpressionKind::kAverage;
    avg.contributors = {la.Get(id0).AsContributor(), la.Get(id3).AsContributor()};
    const std::vector<std::optional<int64_t>> ids = {id0, id3};
    la.PutAverage(avg, ids);
    // The target already holds other entries, so the merged ones are renumbered.
    Library lt(into, Create());
    lt.Add(DeterministicEntry(4, 5));
    lt.Add(DeterministicEntry(1, 5));
  }
  const MergeReport r = MergeLibraries({a}, into);
  EXPECT_EQ(r.averages_added, 1);
  const Library merged(into, LibraryOptions{});
  const auto stored = merged.GetAverage(avg.name);
  ASSERT_TRUE(stored.has_value());
  ASSERT_EQ(stored->entry_ids.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    ASSERT_TRUE(stored->entry_ids[k].has_value());
    EXPECT_EQ(merged.Get(*stored->entry_ids[k]).provenance.video_sha256,
              (k == 0 ? e0 : e3).provenance.video_sha256);
  }
  // The same average again is kept once; a different one of that name is a conflict.
  EXPECT_EQ(MergeLibraries({a}, into).averages_duplicate, 1);
}

TEST(Merge, RefusesTargetAsInputAndMissingInputs) {
  expcap::testing::TempDir dir;
  const auto a = dir / "a.sqlite";
  Library(a, Create()).Add(DeterministicEntry(0, 4));
  EXPECT_THROW(MergeLibraries({a}, a), Error);
  EXPECT_THROW(MergeLibraries({dir / "missing.sqlite"}, dir / "x.sqlite"), Error);
  EXPECT_THROW(MergeLibraries({}, dir / "x.sqlite"), Error);
}

}  // namespace
}  // namespace expcap::library
