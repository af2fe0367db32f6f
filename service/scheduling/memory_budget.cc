// The buffered-input memory budget (see memory_budget.h).
#include "service/scheduling/memory_budget.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace bailando::service {

MemoryBudget::Share::~Share() {
  if (bytes_ > 0) budget_->used_.fetch_sub(bytes_);
}

void MemoryBudget::Share::Release(int64_t bytes) {
  const int64_t released = std::min(std::max<int64_t>(bytes, 0), bytes_);
  if (released == 0) return;
  bytes_ -= released;
  budget_->used_.fetch_sub(released);
}

absl::Status MemoryBudget::Share::Add(int64_t bytes) {
  if (bytes <= 0) return absl::OkStatus();
  int64_t used = budget_->used_.load();
  while (true) {
    if (used + bytes > budget_->limit_) {
      return absl::ResourceExhaustedError(
          absl::StrCat("the server's input buffers are full: ", used, " of ", budget_->limit_,
                       " bytes in use, this call needs ", bytes,
                       " more (max_buffered_bytes); retry later or on another replica"));
    }
    if (budget_->used_.compare_exchange_weak(used, used + bytes)) break;
  }
  bytes_ += bytes;
  return absl::OkStatus();
}

}  // namespace bailando::service
