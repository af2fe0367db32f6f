// Admission control: slots, the bounded queue and its turns per client, the per-client limit,
// withdrawal, draining, idleness.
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
  EXPECT_EQ(admission.Release(1), std::optional<uint64_t>(2));
  EXPECT_EQ(admission.active(), 1);
  EXPECT_EQ(admission.Release(2), std::optional<uint64_t>(3));
  EXPECT_EQ(admission.Release(3), std::nullopt);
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
  EXPECT_EQ(admission.Release(1), std::optional<uint64_t>(3));
}

TEST(AdmissionTest, NoNewcomerOvertakesTheQueue) {
  Admission admission({1, 2});
  ASSERT_TRUE(admission.Admit(1).ok());
  ASSERT_EQ(*admission.Admit(2), Admission::Placement::kQueued);
  // Stream 1's slot went to 2; a newcomer still queues behind.
  ASSERT_EQ(admission.Release(1), std::optional<uint64_t>(2));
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
    ASSERT_EQ(admission.Release(1), std::optional<uint64_t>(2));
    admission.Release(2);
  });
  EXPECT_TRUE(admission.WaitUntilIdle(absl::Seconds(10)));
  finisher.join();
  EXPECT_TRUE(
      admission.WaitUntilIdle(absl::InfiniteDuration()));  // already idle: no overflow, no wait
}

TEST(AdmissionTest, AClientHoldsAtMostItsLimitAndOthersStillGetIn) {
  Admission admission({/*max_active=*/4, /*max_queued=*/4, /*max_per_client=*/2});
  Admission::Refusal refusal = Admission::Refusal::kNone;
  EXPECT_EQ(*admission.Admit(1, "token-a", &refusal), Admission::Placement::kActive);
  EXPECT_EQ(refusal, Admission::Refusal::kNone);
  EXPECT_EQ(*admission.Admit(2, "token-a"), Admission::Placement::kActive);
  const absl::StatusOr<Admission::Placement> refused = admission.Admit(3, "token-a", &refusal);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(refused.status().message().find("max_streams_per_token 2"), std::string::npos)
      << refused.status();
  EXPECT_EQ(refused.status().message().find("token-a"), std::string::npos) << "never the token";
  EXPECT_EQ(refusal, Admission::Refusal::kClientLimit);
  EXPECT_STREQ(Admission::RefusalLabel(refusal), "token_limit");
  EXPECT_EQ(*admission.Admit(4, "token-b"), Admission::Placement::kActive);
  EXPECT_EQ(admission.held_by("token-a"), 2);
  // Queued streams count too; an ended one makes room.
  EXPECT_EQ(admission.Release(1), std::nullopt);
  EXPECT_EQ(*admission.Admit(5, "token-a"), Admission::Placement::kActive);
  EXPECT_EQ(admission.held_by("token-a"), 2);
  // Streams without a token are the anonymous client's: every caller of a server without
  // tokens, so the per-token limit does not apply; only the slots and the queue do.
  EXPECT_TRUE(admission.Admit(6).ok());
  EXPECT_EQ(*admission.Admit(7), Admission::Placement::kQueued);
  EXPECT_EQ(*admission.Admit(8), Admission::Placement::kQueued);
  EXPECT_EQ(admission.held_by(Admission::kAnonymousClient), 3);
}

TEST(AdmissionTest, FreedSlotsGoToTheQueuedClientsInTurn) {
  Admission admission({/*max_active=*/1, /*max_queued=*/10});
  ASSERT_EQ(*admission.Admit(1, "a"), Admission::Placement::kActive);
  for (uint64_t id : {2, 3, 4}) ASSERT_EQ(*admission.Admit(id, "a"), Admission::Placement::kQueued);
  ASSERT_EQ(*admission.Admit(5, "b"), Admission::Placement::kQueued);
  ASSERT_EQ(*admission.Admit(6, "c"), Admission::Placement::kQueued);
  // a queued first, then b and c; each client's own streams oldest first.
  EXPECT_EQ(admission.Release(1), std::optional<uint64_t>(2));
  EXPECT_EQ(admission.Release(2), std::optional<uint64_t>(5));
  EXPECT_EQ(admission.Release(5), std::optional<uint64_t>(6));
  EXPECT_EQ(admission.Release(6), std::optional<uint64_t>(3));
  EXPECT_EQ(admission.Release(3), std::optional<uint64_t>(4));
  EXPECT_EQ(admission.Release(4), std::nullopt);
  EXPECT_TRUE(admission.WaitUntilIdle(absl::ZeroDuration()));
}

TEST(AdmissionTest, AClientWhoseQueuedStreamsAllWithdrewLosesItsTurn) {
  Admission admission({/*max_active=*/1, /*max_queued=*/10});
  ASSERT_TRUE(admission.Admit(1, "a").ok());
  ASSERT_EQ(*admission.Admit(2, "b"), Admission::Placement::kQueued);
  ASSERT_EQ(*admission.Admit(3, "c"), Admission::Placement::kQueued);
  EXPECT_TRUE(admission.Withdraw(2));
  EXPECT_EQ(admission.held_by("b"), 0);
  EXPECT_EQ(admission.queued(), 1);
  EXPECT_EQ(admission.Release(1), std::optional<uint64_t>(3));
  EXPECT_EQ(admission.Release(3), std::nullopt);
}

}  // namespace
}  // namespace bailando::service
