// The batch manifest (batch/manifest.h): columns, quoting, relative paths, every refused row
// named by file and line, and shards that partition the rows deterministically.
#include "expcap/batch/manifest.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <string>

#include "expcap/base/error.h"
#include "test_support.h"

namespace expcap::batch {
namespace {

namespace fs = std::filesystem;

fs::path Write(const expcap::testing::TempDir& dir, const std::string& text) {
  const fs::path p = dir / "manifest.csv";
  std::ofstream(p) << text;
  return p;
}

std::string ErrorOf(const fs::path& p) {
  try {
    ReadManifest(p);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Manifest, ReadsColumnsQuotesAndRelativePaths) {
  expcap::testing::TempDir dir;
  const fs::path p = Write(dir,
                           "# recordings of session 3\n"
                           "video,person,expression,init,neutral,frames,tracker options\n"
                           "clips/a.mp4,p01,happiness,,,,\n"
                           "\n"
                           "/abs/b.mov,p02,surprise,pts/b.pts,12,10:40,\"--refit-every 0  --block 15\"\r\n");
  const auto items = ReadManifest(p);
  ASSERT_EQ(items.size(), 2u);
  EXPECT_EQ(items[0].line, 3);
  EXPECT_EQ(items[0].video, dir.path() / "clips/a.mp4");
  EXPECT_EQ(items[0].person, "p01");
  EXPECT_FALSE(items[0].init.has_value());
  EXPECT_EQ(items[0].neutral, "first");
  EXPECT_FALSE(items[0].frames.has_value());
  EXPECT_TRUE(items[0].tracker_options.empty());
  EXPECT_EQ(items[0].OutputStem(), "p01/happiness/a");
  EXPECT_EQ(items[1].line, 5);
  EXPECT_EQ(items[1].video, fs::path("/abs/b.mov"));
  EXPECT_EQ(*items[1].init, dir.path() / "pts/b.pts");
  EXPECT_EQ(items[1].neutral, "12");
  EXPECT_EQ(items[1].frames->first, 10);
  EXPECT_EQ(items[1].frames->second, 40);
  EXPECT_EQ(items[1].tracker_options,
            (std::vector<std::string>{"--refit-every", "0", "--block", "15"}));
}

TEST(Manifest, RefusedRowsNameFileLineAndField) {
  expcap::testing::TempDir dir;
  const std::string header = "video,person,expression,frames,neutral,tracker_options\n";
  struct Case {
    std::string row, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"a.mp4,,happiness,,,", "person is empty"},
           {"a.mp4,../etc,happiness,,,", "letters, digits"},
           {"a.mp4,p1,happy face,,,", "letters, digits"},
           {",p1,happiness,,,", "video is empty"},
           {"a.mp4,p1,happiness,40:10,,", "frames"},
           {"a.mp4,p1,happiness,x,,", "frames"},
           {"a.mp4,p1,happiness,,sometimes,", "neutral"},
           {"a.mp4,p1,happiness,,,--overlay o.mp4", "set by the batch"},
           {"a.mp4,p1,happiness,,,-o x.json", "set by the batch"},
           {"a.mp4,p1,happiness,,,block 15", "expected `expcap track` options"},
           {"a.mp4,p1,happiness,,,,extra", "fields"},
           {"\"a.mp4,p1,happiness,,,", "unterminated"},
       }) {
    const std::string message = ErrorOf(Write(dir, header + c.row + "\n"));
    EXPECT_NE(message.find("manifest.csv:2"), std::string::npos) << c.row << " -> " << message;
    EXPECT_NE(message.find(c.expect), std::string::npos) << c.row << " -> " << message;
  }
  EXPECT_NE(ErrorOf(Write(dir, "video,person\na.mp4,p1\n")).find("expression"), std::string::npos);
  EXPECT_NE(ErrorOf(Write(dir, "video,person,expression,colour\n")).find("unknown column"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write(dir, "")).find("empty manifest"), std::string::npos);
  EXPECT_NE(ErrorOf(dir / "missing.csv").find("cannot read"), std::string::npos);
  const std::string dup = ErrorOf(Write(dir, "video,person,expression\nx/a.mp4,p,h\ny/a.mp4,p,h\n"));
  EXPECT_NE(dup.find("line 2"), std::string::npos) << dup;
}

TEST(Shard, PartitionsRowsDeterministically) {
  expcap::testing::TempDir dir;
  std::string text = "video,person,expression\n";
  for (int i = 0; i < 23; ++i) text += "v" + std::to_string(i) + ".mp4,p" + std::to_string(i) + ",h\n";
  const auto items = ReadManifest(Write(dir, text));
  for (int n : {1, 2, 3, 7, 30}) {
    std::set<std::string> seen;
    size_t total = 0;
    for (int i = 0; i < n; ++i) {
      const auto part = SelectShard(items, Shard{i, n});
      // Balanced: sizes differ by at most one.
      EXPECT_LE(part.size(), (items.size() + n - 1) / n);
      EXPECT_GE(part.size(), items.size() / n);
      for (const auto& it : part) EXPECT_TRUE(seen.insert(it.person).second) << "in two shards";
      total += part.size();
      // Deterministic: the same selection again.
      const auto again = SelectShard(items, Shard{i, n});
      ASSERT_EQ(again.size(), part.size());
      for (size_t k = 0; k < part.size(); ++k) EXPECT_EQ(again[k].line, part[k].line);
    }
    EXPECT_EQ(total, items.size());
  }
  // Appending rows keeps every earlier row in its shard.
  const auto more = ReadManifest(Write(dir, text + "w.mp4,q,h\nz.mp4,r,h\n"));
  for (int i = 0; i < 3; ++i) {
    const auto before = SelectShard(items, Shard{i, 3});
    const auto after = SelectShard(more, Shard{i, 3});
    for (size_t k = 0; k < before.size(); ++k) EXPECT_EQ(after[k].person, before[k].person);
  }
}

TEST(Shard, Parse) {
  EXPECT_EQ(ParseShard("2/5").index, 2);
  EXPECT_EQ(ParseShard("2/5").count, 5);
  for (const char* bad : {"5/5", "-1/3", "1", "a/b", "1/0", "1/2/3", "1/2x"}) {
    EXPECT_THROW(ParseShard(bad), Error) << bad;
  }
}

}  // namespace
}  // namespace expcap::batch
