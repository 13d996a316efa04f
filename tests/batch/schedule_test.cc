// RunBatch's order of work: longest item first (LPT), unreadable items last, the manifest's order
// for ties and for one job. Generated clips of known lengths and sizes.
#include <gtest/gtest.h>

#include <fstream>
#include <vector>

#include "expcap/batch/batch.h"
#include "expcap/samples/synthetic.h"
#include "test_support.h"

namespace expcap::batch {
namespace {

ManifestItem Item(const std::filesystem::path& video) {
  ManifestItem item;
  item.video = video;
  return item;
}

TEST(Schedule, LongestFirstUnreadableLastManifestOrderForOneJob) {
  testing::TempDir dir;
  samples::ClipOptions o;
  o.width = 160;
  o.height = 120;
  o.iod_px = 40;
  const samples::Person person = samples::MakePerson(0, 5, 40.0);
  std::vector<ManifestItem> items;
  // 0: 10 frames; 1: 45 frames; 2: 20 frames; 3: not a video; 4: 20 frames at 4x the pixels
  // (frames x sqrt(pixels): twice item 2's work); 5: missing.
  for (const auto& [frames, scale] : std::vector<std::pair<int, int>>{{10, 1}, {45, 1}, {20, 1}}) {
    o.frames = frames;
    o.width = 160 * scale;
    o.height = 120 * scale;
    items.push_back(
        Item(samples::WriteClip(person, o, dir.path(), "c" + std::to_string(items.size())).video));
  }
  std::ofstream(dir.path() / "broken.mp4") << "not a video";
  items.push_back(Item(dir.path() / "broken.mp4"));
  o.frames = 20;
  o.width = 320;
  o.height = 240;
  o.iod_px = 80;
  items.push_back(Item(samples::WriteClip(samples::MakePerson(0, 5, 80.0), o, dir.path(), "big").video));
  items.push_back(Item(dir.path() / "missing.mp4"));

  EXPECT_EQ(ScheduleOrder(items, 2), (std::vector<size_t>{1, 4, 2, 0, 3, 5}));
  EXPECT_EQ(ScheduleOrder(items, 8), (std::vector<size_t>{1, 4, 2, 0, 3, 5}));
  EXPECT_EQ(ScheduleOrder(items, 1), (std::vector<size_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_TRUE(ScheduleOrder({}, 2).empty());
}

}  // namespace
}  // namespace expcap::batch
