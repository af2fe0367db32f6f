// The input memory budget: shares add up across calls, a share that would pass the limit is
// refused without adding, and a share gives back what its call let go of (Release) or all of it
// when destroyed.
#include "service/scheduling/memory_budget.h"

#include <gtest/gtest.h>

namespace bailando::service {
namespace {

TEST(MemoryBudgetTest, SharesAddUpAndAreRefusedPastTheLimit) {
  MemoryBudget budget(1000);
  MemoryBudget::Share a(&budget), b(&budget);
  EXPECT_TRUE(a.Add(600).ok());
  const absl::Status refused = b.Add(401);
  EXPECT_EQ(refused.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(refused.message().find("(max_buffered_bytes)"), std::string::npos) << refused;
  EXPECT_EQ(b.bytes(), 0) << "a refused Add adds nothing";
  EXPECT_TRUE(b.Add(400).ok());
  EXPECT_EQ(budget.used(), 1000);
}

// A live stream's PCM: each chunk is counted while the front end reads it and released after, so
// a stream of any length holds only what it keeps.
TEST(MemoryBudgetTest, ReleaseGivesBackPartOfAShare) {
  MemoryBudget budget(1000);
  MemoryBudget::Share live(&budget);
  for (int chunk = 0; chunk < 100; ++chunk) {  // 100 x 900 bytes through a 1000-byte budget
    ASSERT_TRUE(live.Add(900).ok()) << "chunk " << chunk;
    live.Release(900);
  }
  EXPECT_EQ(live.bytes(), 0);
  EXPECT_EQ(budget.used(), 0);
  ASSERT_TRUE(live.Add(300).ok());
  live.Release(100);
  EXPECT_EQ(live.bytes(), 200);
  EXPECT_EQ(budget.used(), 200);
  // Never more than the share holds, and never a negative amount: another call's bytes stay.
  MemoryBudget::Share other(&budget);
  ASSERT_TRUE(other.Add(500).ok());
  live.Release(10'000);
  live.Release(-50);
  EXPECT_EQ(live.bytes(), 0);
  EXPECT_EQ(budget.used(), 500);
}

TEST(MemoryBudgetTest, ADestroyedShareGivesBackTheRest) {
  MemoryBudget budget(1000);
  {
    MemoryBudget::Share share(&budget);
    ASSERT_TRUE(share.Add(700).ok());
    share.Release(200);
    EXPECT_EQ(budget.used(), 500);
  }
  EXPECT_EQ(budget.used(), 0);
}

}  // namespace
}  // namespace bailando::service
