// Storage of entries and averages: what goes in comes out, bit for bit, with its provenance;
// import(export(library)) reproduces every value in both exchange formats.
#include "expcap/library/library.h"

#include <fstream>

#include <gtest/gtest.h>

#include "entry_compare.h"
#include "expcap/base/error.h"
#include "expcap/library/exchange.h"
#include "library_test_util.h"
#include "test_support.h"

namespace expcap::library {
namespace {

using testing::DeterministicEntry;
using testing::ExpectContentEqual;
using testing::ExpectEntriesEqual;

LibraryOptions Create() {
  LibraryOptions o;
  o.create_if_missing = true;
  return o;
}

// An average over entries, as the averaging module would make one (values need not be a real mean
// here: storage must keep whatever it is given).
averaging::Expression FakeAverage(const std::string& name, const std::vector<Entry>& members, int frames) {
  averaging::Expression x;
  x.name = name;
  x.kind = averaging::ExpressionKind::kAverage;
  x.fps = 30.0 / 1.1;
  x.apex_index = frames - 2;
  x.neutral_in_canonical = members.front().neutral_in_canonical;
  for (int k = 0; k < frames; ++k) {
    x.mean_displacement.push_back(members.front().displacement[static_cast<size_t>(k)] * 0.5);
    x.stddev_displacement.push_back(members.back().displacement[static_cast<size_t>(k)] * 0.25);
  }
  for (const Entry& e : members) x.contributors.push_back(e.AsContributor());
  x.alignment = "linear";
  x.generator = "test";
  x.settings_json = "{\"frames\": 21, \"note\": \"x,\\\"y\\\"\"}";
  return x;
}

TEST(Library, AddedEntryReadsBackBitForBit) {
  expcap::testing::TempDir dir;
  Library lib(dir / "lib.sqlite", Create());
  const Entry in = DeterministicEntry(7, 33);
  const int64_t id = lib.Add(in);
  const Entry out = lib.Get(id);
  EXPECT_EQ(out.id, id);
  EXPECT_FALSE(out.provenance.created_at.empty());
  EXPECT_EQ(out.provenance.expcap_version.rfind("expcap ", 0), 0u);
  Entry expected = in;
  expected.id = id;
  expected.provenance.created_at = out.provenance.created_at;
  expected.provenance.expcap_version = out.provenance.expcap_version;
  ExpectEntriesEqual(out, expected);
  EXPECT_EQ(lib.IntegrityCheck(), "ok");
  EXPECT_EQ(lib.schema_version(), LatestSchemaVersion());
}

TEST(Library, FindListAndRemove) {
  expcap::testing::TempDir dir;
  Library lib(dir / "lib.sqlite", Create());
  std::vector<int64_t> ids;
  for (int k = 0; k < 6; ++k) ids.push_back(lib.Add(DeterministicEntry(k, 5 + k)));
  EXPECT_EQ(lib.Find("", "").size(), 6u);
  EXPECT_EQ(lib.Find("expr0", "").size(), 2u);  // seeds 0 and 3
  EXPECT_EQ(lib.Find("expr1", "person,1").size(), 1u);
  EXPECT_EQ(lib.People().size(), 5u);
  const auto summary = lib.List("expr2");
  ASSERT_EQ(summary.size(), 2u);  // seeds 2 and 5
  EXPECT_EQ(summary[0].num_frames, 7);
  EXPECT_GT(summary[0].peak_displacement, 0.0);

  lib.Remove(ids[2]);
  EXPECT_EQ(lib.Find("", "").size(), 5u);
  EXPECT_THROW(lib.Get(ids[2]), Error);
  EXPECT_THROW(lib.Remove(ids[2]), Error);
  EXPECT_EQ(lib.IntegrityCheck(), "ok");
}

TEST(Library, AverageKeepsProvenanceAfterItsEntryIsRemoved) {
  expcap::testing::TempDir dir;
  Library lib(dir / "lib.sqlite", Create());
  std::vector<Entry> members;
  std::vector<std::optional<int64_t>> ids;
  for (int k : {0, 3}) {
    ids.push_back(lib.Add(DeterministicEntry(k, 12)));
    members.push_back(lib.Get(*ids.back()));
  }
  const averaging::Expression avg = FakeAverage("expr0", members, 12);
  lib.PutAverage(avg, ids);
  auto stored = lib.GetAverage("expr0");
  ASSERT_TRUE(stored.has_value());
  StoredAverage expected;
  expected.expression = avg;
  expected.entry_ids = ids;
  expected.created_at = stored->created_at;
  testing::ExpectAveragesEqual(*stored, expected);

  lib.Remove(*ids[0]);
  stored = lib.GetAverage("expr0");
  ASSERT_TRUE(stored.has_value());
  EXPECT_FALSE(stored->entry_ids[0].has_value());
  EXPECT_EQ(stored->entry_ids[1], ids[1]);
  testing::ExpectContributorsEqual(stored->expression.contributors[0], members[0].AsContributor());

  // Rebuilding replaces; removing works once.
  lib.PutAverage(FakeAverage("expr0", {members[1]}, 12), std::vector<std::optional<int64_t>>{ids[1]});
  EXPECT_EQ(lib.GetAverage("expr0")->expression.contributors.size(), 1u);
  EXPECT_EQ(lib.Averages().size(), 1u);
  lib.RemoveAverage("expr0");
  EXPECT_FALSE(lib.GetAverage("expr0").has_value());
  EXPECT_THROW(lib.RemoveAverage("expr0"), Error);
}

TEST(Library, InvalidEntriesAreRefused) {
  expcap::testing::TempDir dir;
  Library lib(dir / "lib.sqlite", Create());
  Entry nan = DeterministicEntry(1, 4);
  nan.displacement[2][10].x() = std::nan("");
  EXPECT_THROW(lib.Add(nan), Error);
  Entry sizes = DeterministicEntry(1, 4);
  sizes.timestamps_s.pop_back();
  EXPECT_THROW(lib.Add(sizes), Error);
  Entry nameless = DeterministicEntry(1, 4);
  nameless.person.clear();
  EXPECT_THROW(lib.Add(nameless), Error);
  EXPECT_TRUE(lib.Find("", "").empty());
}

LibraryContent SampleContent(Library& lib) {
  std::vector<Entry> members;
  std::vector<std::optional<int64_t>> ids;
  for (int k = 0; k < 5; ++k) {
    ids.push_back(lib.Add(DeterministicEntry(k, 9 + k)));
    members.push_back(lib.Get(*ids.back()));
  }
  lib.Remove(*ids[1]);  // a gap in the ids, and an average member whose entry is gone
  lib.PutAverage(FakeAverage("expr0", members, 9), ids);
  return lib.ReadAll();
}

class Exchange : public ::testing::TestWithParam<ExchangeFormat> {};

TEST_P(Exchange, ImportOfExportReproducesEveryValue) {
  expcap::testing::TempDir dir;
  Library a(dir / "a.sqlite", Create());
  const LibraryContent original = SampleContent(a);
  ASSERT_EQ(original.entries.size(), 4u);
  const auto path = dir / (GetParam() == ExchangeFormat::kJson ? "lib.json" : "lib_csv");
  ExportContent(original, GetParam(), path);

  const LibraryContent read = ImportContent(path);
  ExpectContentEqual(read, original);

  Library b(dir / "b.sqlite", Create());
  const auto id_map = b.Merge(read);
  for (const auto& [from, to] : id_map) EXPECT_EQ(from, to);  // an empty library keeps ids
  ExpectContentEqual(b.ReadAll(), original);
  EXPECT_EQ(b.IntegrityCheck(), "ok");
}

TEST_P(Exchange, ImportIntoANonEmptyLibraryRenumbersAndRelinks) {
  expcap::testing::TempDir dir;
  Library a(dir / "a.sqlite", Create());
  const LibraryContent original = SampleContent(a);
  const auto path = dir / (GetParam() == ExchangeFormat::kJson ? "lib.json" : "lib_csv");
  ExportContent(original, GetParam(), path);
  Library b(dir / "b.sqlite", Create());
  for (int k = 0; k < 3; ++k) b.Add(DeterministicEntry(40 + k, 3));  // takes ids 1..3
  const auto id_map = b.Merge(ImportContent(path));
  const LibraryContent merged = b.ReadAll();
  EXPECT_EQ(merged.entries.size(), 7u);
  for (const auto& [from, to] : id_map) {
    const Entry& orig = *std::find_if(original.entries.begin(), original.entries.end(),
                                      [&](const Entry& e) { return e.id == from; });
    Entry moved = b.Get(to);
    moved.id = from;
    ExpectEntriesEqual(moved, orig);
  }
  const auto avg = b.GetAverage("expr0");
  ASSERT_TRUE(avg.has_value());
  for (size_t k = 0; k < avg->entry_ids.size(); ++k) {
    const auto& old = original.averages[0].entry_ids[k];
    if (!old) {
      EXPECT_FALSE(avg->entry_ids[k].has_value());
      continue;
    }
    const auto it = std::find_if(id_map.begin(), id_map.end(), [&](auto p) { return p.first == *old; });
    ASSERT_NE(it, id_map.end());
    EXPECT_EQ(avg->entry_ids[k], it->second);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, Exchange,
                         ::testing::Values(ExchangeFormat::kJson, ExchangeFormat::kCsv),
                         [](const auto& info) { return info.param == ExchangeFormat::kJson ? "Json" : "Csv"; });

TEST(Exchange, MalformedImportsAreRefusedNamingTheProblem) {
  expcap::testing::TempDir dir;
  Library a(dir / "a.sqlite", Create());
  const LibraryContent c = SampleContent(a);
  ExportContent(c, ExchangeFormat::kCsv, dir / "csv");
  // A non-number in a frame row.
  {
    std::ifstream in(dir / "csv" / "entry_frames.csv");
    std::string header, row;
    std::getline(in, header);
    std::getline(in, row);
    std::ofstream out(dir / "csv" / "entry_frames.csv");
    const auto comma = row.find(',', row.find(',', row.find(',') + 1) + 1);
    out << header << "\n" << row.substr(0, comma + 1) << "abc" << row.substr(row.find(',', comma + 1)) << "\n";
  }
  try {
    ImportContent(dir / "csv");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("entry_frames.csv:2: field dx_0: not a finite number 'abc'"),
              std::string::npos) << e.what();
  }
  // JSON: wrong format tag, missing field, not JSON at all.
  std::ofstream(dir / "other.json") << "{\"format\":\"expcap-shapes\"}";
  EXPECT_THROW(ImportContent(dir / "other.json"), Error);
  std::string text = ContentToJsonText(c);
  text.replace(text.find("\"fps\""), 5, "\"fpz\"");
  EXPECT_THROW(ContentFromJsonText(text, "x.json"), Error);
  std::ofstream(dir / "junk.json") << "not json";
  EXPECT_THROW(ImportContent(dir / "junk.json"), Error);
  EXPECT_THROW(ImportContent(dir / "absent.json"), Error);
}

}  // namespace
}  // namespace expcap::library
