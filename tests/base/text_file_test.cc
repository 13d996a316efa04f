// ReadFileText and ParseJsonText: the bytes exactly (binary, NUL and CR kept), and every failure
// one line naming the file.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <string>

#include "expcap/base/error.h"
#include "expcap/base/text_file.h"
#include "test_support.h"

namespace expcap {
namespace {

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(TextFile, ReadsTheBytesExactly) {
  testing::TempDir dir;
  const std::string bytes = std::string("a,b\r\n\0x\xEF\xBB\xBF", 10);
  std::ofstream(dir.path() / "f.txt", std::ios::binary) << bytes;
  EXPECT_EQ(ReadFileText(dir.path() / "f.txt"), bytes);
  std::ofstream(dir.path() / "empty.txt", std::ios::binary);
  EXPECT_EQ(ReadFileText(dir.path() / "empty.txt"), "");
}

TEST(TextFile, FailuresAreOneLineNamingTheFile) {
  testing::TempDir dir;
  const std::string missing = MessageOf([&] { ReadFileText(dir.path() / "none.csv", "a CSV"); });
  EXPECT_EQ(missing, (dir.path() / "none.csv").string() + ": file not found");
  const std::string folder = MessageOf([&] { ReadFileText(dir.path(), "a points file"); });
  EXPECT_EQ(folder, dir.path().string() + ": is a folder, expected a points file");
  for (const std::string& m : {missing, folder}) EXPECT_EQ(m.find('\n'), std::string::npos);
}

TEST(TextFile, JsonErrorsAreOneLineErrors) {
  EXPECT_EQ(ParseJsonText(R"({"a": [1, 2.5]})", "x.json")["a"][1].get<double>(), 2.5);
  for (const std::string bad : {"{\"a\": ", "", "[1e7379408499]", "{\"a\":\n1,\n}"}) {
    const std::string m = MessageOf([&] { ParseJsonText(bad, "x.json"); });
    EXPECT_TRUE(m.starts_with("x.json: not valid JSON: ")) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace expcap
