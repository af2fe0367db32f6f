// Deterministic, resumable batches.
#include "core/train/window_sampler.h"

#include <gtest/gtest.h>

#include <set>

namespace bailando::train {
namespace {

TEST(WindowSampler, AnEpochVisitsEveryWindowOnceAndRepeatsForTheSameSeed) {
  WindowSampler a(10, 5, 7), b(10, 5, 7), c(10, 5, 8);
  EXPECT_EQ(a.steps_per_epoch(), 2);
  std::set<int64_t> seen;
  for (int64_t step = 0; step < 2; ++step) {
    for (int64_t i : a.Batch(step)) seen.insert(i);
  }
  EXPECT_EQ(seen.size(), 10u);
  // Step 3 computed directly equals step 3 after walking steps 0..2 (what resuming relies on).
  for (int64_t s = 0; s < 3; ++s) b.Batch(s);
  WindowSampler fresh(10, 5, 7);
  EXPECT_EQ(b.Batch(3), fresh.Batch(3));
  EXPECT_NE(a.Batch(2), c.Batch(2));
  EXPECT_NE(a.Batch(0), a.Batch(2)) << "epochs should be shuffled differently";
}

TEST(WindowSampler, FewerWindowsThanABatchWrapAround) {
  WindowSampler s(3, 8, 1);
  EXPECT_EQ(s.steps_per_epoch(), 1);
  std::vector<int64_t> batch = s.Batch(0);
  ASSERT_EQ(batch.size(), 8u);
  for (int64_t i : batch) EXPECT_LT(i, 3);
}

TEST(MixSeed, DependsOnEveryInput) {
  EXPECT_NE(MixSeed(1, 2, 3), MixSeed(1, 2, 4));
  EXPECT_NE(MixSeed(1, 2, 3), MixSeed(2, 2, 3));
  EXPECT_EQ(MixSeed(1, 2, 3), MixSeed(1, 2, 3));
}

}  // namespace
}  // namespace bailando::train
