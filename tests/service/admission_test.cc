// Admission control: slots, the bounded FIFO, withdrawal, draining, idleness.
#include "service/scheduling/admission.h"

#include <gtest/gtest.h>

#include <thread>

namespace bailando::service {
namespace {

TEST(AdmissionTest, ActiveThenQueuedThenResourceExhausted) {
  Admission admission({/*max_active=*/2, /*max_queued=*/1});
  EXPECT_EQ(*admission.Admit(1), Admission::Placement::kActive);
  EXPECT_EQ(*admission.Admit(2), Admission::Placement::kActive);
  EXPECT_EQ(*admission.Admit(3), Admission::Placement::kQueued);
  const absl::StatusOr<Admission::Placement> rejected = admission.Admit(4);
  EXPECT_EQ(rejected.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(rejected.status().message().find("2 active streams (max 2)"), std::string::npos);
  EXPECT_EQ(admission.active(), 2);
  EXPECT_EQ(admission.queued(), 1);
}

TEST(AdmissionTest, ReleaseHandsTheSlotToTheOldestQueuedStream) {
  Admission admission({1, 3});
  ASSERT_EQ(*admission.Admit(1), Admission::Placement::kActive);
  ASSERT_EQ(*admission.Admit(2), Admission::Placement::kQueued);
  ASSERT_EQ(*admission.Admit(3), Admission::Placement::kQueued);
  EXPECT_EQ(admission.Release(), std::optional<uint64_t>(2));
  EXPECT_EQ(admission.active(), 1);
  EXPECT_EQ(admission.Release(), std::optional<uint64_t>(3));
  EXPECT_EQ(admission.Release(), std::nullopt);
  EXPECT_EQ(admission.active(), 0);
}

TEST(AdmissionTest, QueuedStreamsCanWithdraw) {
  Admission admission({1, 3});
  ASSERT_TRUE(admission.Admit(1).ok());
  ASSERT_TRUE(admission.Admit(2).ok());
  ASSERT_TRUE(admission.Admit(3).ok());
  EXPECT_TRUE(admission.Withdraw(2));
  EXPECT_FALSE(admission.Withdraw(2));
  EXPECT_FALSE(admission.Withdraw(1));  // active, not queued
  EXPECT_EQ(admission.Release(), std::optional<uint64_t>(3));
}

TEST(AdmissionTest, NoNewcomerOvertakesTheQueue) {
  Admission admission({1, 2});
  ASSERT_TRUE(admission.Admit(1).ok());
  ASSERT_EQ(*admission.Admit(2), Admission::Placement::kQueued);
  // Stream 1's slot went to 2; a newcomer still queues behind.
  ASSERT_EQ(admission.Release(), std::optional<uint64_t>(2));
  EXPECT_EQ(*admission.Admit(3), Admission::Placement::kQueued);
}

TEST(AdmissionTest, DrainingRejectsNewStreamsButKeepsAdmittedOnes) {
  Admission admission({1, 1});
  ASSERT_TRUE(admission.Admit(1).ok());
  ASSERT_TRUE(admission.Admit(2).ok());
  admission.StartDraining();
  EXPECT_TRUE(admission.draining());
  EXPECT_EQ(admission.Admit(3).status().code(), absl::StatusCode::kUnavailable);
  EXPECT_FALSE(admission.WaitUntilIdle(absl::Milliseconds(10)));
  std::thread finisher([&] {
    ASSERT_EQ(admission.Release(), std::optional<uint64_t>(2));
    admission.Release();
  });
  EXPECT_TRUE(admission.WaitUntilIdle(absl::Seconds(10)));
  finisher.join();
  EXPECT_TRUE(
      admission.WaitUntilIdle(absl::InfiniteDuration()));  // already idle: no overflow, no wait
}

}  // namespace
}  // namespace bailando::service
