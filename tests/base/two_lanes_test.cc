// TwoLanes: both lanes run every time, on two threads, the results of a split float sum are
// bit-identical to one lane's, and exceptions reach the caller.
#include "expcap/base/two_lanes.h"

#include <cstring>
#include <random>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace expcap {
namespace {

TEST(TwoLanes, BothLanesRunEveryCallOnTwoThreads) {
  TwoLanes lanes;
  for (int k = 0; k < 2000; ++k) {
    int ran[2] = {0, 0};
    std::thread::id ids[2];
    lanes.Run([&](int lane) {
      ++ran[lane];
      ids[lane] = std::this_thread::get_id();
    });
    ASSERT_EQ(ran[0], 1) << k;
    ASSERT_EQ(ran[1], 1) << k;
    ASSERT_EQ(ids[0], std::this_thread::get_id());
    ASSERT_NE(ids[1], ids[0]);
    if (k % 500 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));  // worker sleeps
  }
}

// The tracker's use: accumulate many vectors into one, each lane owning a fixed half of the
// elements, every element summed in the same order: equal bit for bit to the one-lane sum.
TEST(TwoLanes, SplitSumIsBitIdentical) {
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.f, 1.f);
  const size_t dims = 136, count = 500;
  std::vector<float> rows(dims * count);
  for (float& v : rows) v = n(rng);
  std::vector<float> one(dims, 0.1f), two(dims, 0.1f);
  for (size_t t = 0; t < count; ++t) {
    for (size_t k = 0; k < dims; ++k) one[k] += rows[t * dims + k];
  }
  TwoLanes lanes;
  lanes.Run([&](int lane) {
    const size_t b = lane == 0 ? 0 : 64, e = lane == 0 ? 64 : dims;
    for (size_t t = 0; t < count; ++t) {
      for (size_t k = b; k < e; ++k) two[k] += rows[t * dims + k];
    }
  });
  EXPECT_EQ(std::memcmp(one.data(), two.data(), dims * sizeof(float)), 0);
}

TEST(TwoLanes, ExceptionsOfEitherLaneReachTheCaller) {
  TwoLanes lanes;
  for (int bad : {0, 1}) {
    EXPECT_THROW(lanes.Run([&](int lane) {
      if (lane == bad) throw std::runtime_error("lane failed");
    }),
                 std::runtime_error);
  }
  int ran = 0;
  lanes.Run([&](int) { __atomic_add_fetch(&ran, 1, __ATOMIC_RELAXED); });
  EXPECT_EQ(ran, 2);  // still usable after a failure
}

}  // namespace
}  // namespace expcap
