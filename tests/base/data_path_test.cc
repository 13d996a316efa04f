// FindDataFile: $EXPCAP_DATA_DIR first, then the compiled-in folders; a miss names them all.
#include "expcap/base/data_path.h"

#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "test_support.h"

namespace expcap {
namespace {

class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(name_, old_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(DataPath, EnvironmentFolderComesFirst) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir / "sub");
  std::ofstream(dir / "sub" / "thing.json") << "{}";
  ScopedEnv env("EXPCAP_DATA_DIR", dir.path().string());
  EXPECT_EQ(DataSearchPath().front(), dir.path());
  EXPECT_EQ(FindDataFile("sub/thing.json"), dir.path() / "sub" / "thing.json");
}

TEST(DataPath, MissingFileNamesEveryFolderSearched) {
  testing::TempDir dir;
  ScopedEnv env("EXPCAP_DATA_DIR", dir.path().string());
  try {
    FindDataFile("no-such-model-anywhere.json");
    FAIL() << "found a file that does not exist";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const auto& folder : DataSearchPath()) {
      EXPECT_NE(what.find(folder.string()), std::string::npos) << what;
    }
    EXPECT_NE(what.find("EXPCAP_DATA_DIR"), std::string::npos);
  }
  EXPECT_THROW(FindDataFile(""), Error);
}

TEST(DataPath, SourceTreeModelsFolderIsSearched) {
  // The last folder is the source tree's models/ (compiled in); it exists in a checkout.
  const auto dirs = DataSearchPath();
  ASSERT_GE(dirs.size(), 2u);
  EXPECT_EQ(dirs.back().filename(), "models");
}

}  // namespace
}  // namespace expcap
