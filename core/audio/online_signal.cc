// The live signal's bounded history and frame windows (see header).
#include "core/audio/online_signal.h"

#include <algorithm>

#include "core/audio/padding.h"

namespace bailando::audio {

OnlineSignal::OnlineSignal(int hop, int past, int future)
    : hop_(hop), past_(past), future_(future) {}

void OnlineSignal::Append(absl::Span<const float> samples) {
  kept_.insert(kept_.end(), samples.begin(), samples.end());
  size_ += static_cast<int64_t>(samples.size());
}

void OnlineSignal::End() { ended_ = true; }

bool OnlineSignal::FrameReady(int64_t t) const {
  if (ended_) return t < 1 + size_ / hop_;
  // Frame 0 reflects sample `future` into its first value (numpy's reflect skips the edge).
  return t * hop_ + future_ + 1 <= size_;
}

float OnlineSignal::Sample(int64_t i, WindowPadding padding) const {
  if (i < 0 || i >= size_) {
    if (padding == WindowPadding::kZero) return 0.0f;
    i = ReflectIndex(i, size_);
  }
  return kept_[static_cast<size_t>(i - kept_begin_)];
}

void OnlineSignal::Window(int64_t t, int before, int after, WindowPadding padding,
                          float* out) const {
  const int64_t first = t * hop_ - before;
  const int64_t end = t * hop_ + after;
  if (first >= kept_begin_ && end <= size_) {  // inside: a plain copy
    std::copy(kept_.begin() + (first - kept_begin_), kept_.begin() + (end - kept_begin_), out);
    return;
  }
  for (int64_t i = first; i < end; ++i) *out++ = Sample(i, padding);
}

void OnlineSignal::Release(int64_t t) {
  // Keep what frame t reads before its centre, and the start of the signal while a reflection at
  // the end could still reach it (a signal shorter than two windows).
  const int64_t keep_from = std::max<int64_t>(0, t * hop_ - past_);
  if (keep_from < 2 * (past_ + future_)) return;
  // Erase in blocks, so that the copy is amortised over many frames.
  const int64_t drop = keep_from - kept_begin_;
  if (drop < 4 * hop_ + past_) return;
  kept_.erase(kept_.begin(), kept_.begin() + drop);
  kept_begin_ = keep_from;
}

}  // namespace bailando::audio
