// Forward-only beat DP with fixed-lag commits (see header).
#include "core/audio/online_beat_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace bailando::audio {

OnlineBeatTracker::OnlineBeatTracker(const TempoConfig& config, double tightness)
    : config_(config),
      tightness_(tightness),
      tempo_decay_(std::exp(-static_cast<double>(config.hop_length) /
                            (kTempoTimeConstantSeconds * config.sr))),
      recent_onsets_(static_cast<size_t>(TempoWindowFrames(config)), 0.0f),
      autocorrelation_(static_cast<int>(TempoWindowFrames(config))),
      column_(static_cast<size_t>(TempoWindowFrames(config))),
      decayed_sum_(static_cast<size_t>(TempoWindowFrames(config)), 0.0),
      mean_autocorrelation_(static_cast<size_t>(TempoWindowFrames(config)), 0.0),
      normalized_(kHistoryFrames),
      local_score_(kHistoryFrames),
      cumulative_(kHistoryFrames),
      backlink_(kHistoryFrames) {}

void OnlineBeatTracker::UpdateTempo(float onset) {
  std::rotate(recent_onsets_.begin(), recent_onsets_.begin() + 1, recent_onsets_.end());
  recent_onsets_.back() = onset;
  any_onset_ = any_onset_ || onset != 0.0f;
  if (!any_onset_) return;  // librosa finds no tempo in an all-zero envelope
  // The exponentially weighted mean of the trailing windows' autocorrelations, normalised by the
  // weights so far (an unbiased start).
  autocorrelation_.Compute(recent_onsets_.data(), column_.data());
  decayed_count_ = tempo_decay_ * decayed_count_ + 1.0;
  for (size_t l = 0; l < column_.size(); ++l) {
    decayed_sum_[l] = tempo_decay_ * decayed_sum_[l] + column_[l];
    mean_autocorrelation_[l] = decayed_sum_[l] / decayed_count_;
  }
  bpm_ = TempoFromAutocorrelation(mean_autocorrelation_, config_);
  const double fps = config_.sr / config_.hop_length;
  const int64_t period = bpm_ > 0 ? static_cast<int64_t>(std::nearbyint(60.0 * fps / bpm_)) : 0;
  if (period != period_) {
    period_ = period;
    kernel_ = period > 0 ? BeatLocalScoreKernel(period) : std::vector<double>();
    weights_ = period > 0 ? BeatTransitionWeights(period, tightness_) : std::vector<double>();
    Rescore();
  }
}

void OnlineBeatTracker::Rescore() {
  // The uncommitted frames are scored again with the new period (their predecessors before the
  // last commit keep their scores); before any commit, from the oldest frame kept.
  const int64_t end = next_scored_;
  int64_t from = std::max<int64_t>(0, end - kHistoryFrames + 2 * period_ + 1);
  if (last_committed_ >= 0) {
    from = std::max(from, last_committed_ + 1);
  } else {
    first_beat_ = true;
    max_local_score_ = 0;
  }
  for (int64_t i = from; i < end; ++i) ScoreFrame(i, frames_ - 1);
}

void OnlineBeatTracker::Push(float onset, std::vector<int64_t>* committed) {
  newest_is_beat_ = false;
  UpdateTempo(onset);
  const int64_t t = frames_++;
  // Welford's running mean and variance; onset / std(ddof=1) in float32, as librosa normalises.
  const double delta = onset - mean_;
  mean_ += delta / static_cast<double>(frames_);
  m2_ += delta * (onset - mean_);
  const float sd = frames_ > 1 ? static_cast<float>(std::sqrt(m2_ / (frames_ - 1))) : 0.0f;
  normalized_[Slot(t)] = sd > 0 ? onset / sd : onset;
  // The Gaussian is cut at period / 8 frames (below e^-8): frame i's score waits that long.
  while (next_scored_ + period_ / 8 <= t) {
    const int64_t i = next_scored_;
    ScoreFrame(i, t);
    // Until the tempo window has half filled (its Hann window weighs the newest onsets least),
    // the period is a guess: beats wait, and the first commit takes the path back to the start.
    const int64_t warmup = static_cast<int64_t>(recent_onsets_.size()) / 2;
    if (period_ > 0 && i >= std::max(period_, warmup)) {
      CommitPath(BestRecentFrame(i), i - period_, committed);
    }
  }
}

void OnlineBeatTracker::ScoreFrame(int64_t i, int64_t last) {
  next_scored_ = i + 1;
  // scipy.signal.convolve(z, g, 'same'): ls[i] = sum_j z[i - j] g[j], |j| <= period / 8.
  double ls = 0.0;
  if (period_ > 0) {
    const int64_t half_width = period_ / 8;
    for (int64_t j = -half_width; j <= half_width; ++j) {
      const int64_t k = i - j;
      if (k < 0 || k > last) continue;
      ls += normalized_[Slot(k)] * kernel_[static_cast<size_t>(j + period_)];
    }
  }
  local_score_[Slot(i)] = ls;
  max_local_score_ = std::max(max_local_score_, ls);
  if (period_ == 0) {  // no tempo yet: every frame starts a path
    cumulative_[Slot(i)] = ls;
    backlink_[Slot(i)] = -1;
    return;
  }
  // Offsets reaching before frame 0 keep their weight alone (librosa's z_pad), not -inf.
  const int64_t d_first = BeatFirstOffset(period_);
  int64_t best_prev = -1;
  double best = -std::numeric_limits<double>::infinity();
  for (size_t w = 0; w < weights_.size(); ++w) {
    const int64_t prev = i + d_first + static_cast<int64_t>(w);
    const double cand = weights_[w] + (prev >= 0 ? cumulative_[Slot(prev)] : 0.0);
    if (cand > best) {
      best = cand;
      best_prev = prev;
    }
  }
  cumulative_[Slot(i)] = ls + best;
  // Before the first real onset (librosa: 1% of the song's largest local score; here of the
  // largest so far) a frame starts a path.
  const bool starts_path = first_beat_ && ls < 0.01 * max_local_score_;
  backlink_[Slot(i)] = starts_path ? -1 : best_prev;
  if (!starts_path) first_beat_ = false;
}

int64_t OnlineBeatTracker::BestRecentFrame(int64_t i) const {
  int64_t best = i;
  for (int64_t j = std::max<int64_t>(0, i - period_ + 1); j <= i; ++j) {
    if (cumulative_[Slot(j)] > cumulative_[Slot(best)]) best = j;
  }
  return best;
}

void OnlineBeatTracker::CommitPath(int64_t end, int64_t latest_allowed,
                                   std::vector<int64_t>* committed) {
  const int64_t newest = next_scored_ - 1;
  const int64_t min_gap = (period_ + 1) / 2;
  if (end == newest && end - last_newest_beat_ >= min_gap) {
    newest_is_beat_ = true;
    last_newest_beat_ = end;
  }
  // The path back from `end` to the last commit (within the rings), newest first.
  std::vector<int64_t> path;
  const int64_t oldest_kept = std::max<int64_t>(0, newest - kHistoryFrames + 1);
  for (int64_t f = end; f > last_committed_ && f >= oldest_kept; f = backlink_[Slot(f)]) {
    path.push_back(f);
  }
  for (auto it = path.rbegin(); it != path.rend(); ++it) {
    if (*it > latest_allowed) break;
    if (last_committed_ >= 0 && *it - last_committed_ < min_gap) continue;
    committed->push_back(*it);
    last_committed_ = *it;
    const double ls = local_score_[Slot(*it)];
    committed_score_squares_ += ls * ls;
    ++committed_count_;
  }
}

void OnlineBeatTracker::Finish(std::vector<int64_t>* committed) {
  newest_is_beat_ = false;
  const int64_t t = frames_ - 1;
  // The frames still waiting for later ones are scored as 'same' convolution scores the end.
  while (next_scored_ <= t) ScoreFrame(next_scored_, t);
  if (period_ == 0 || t < 0) return;
  const double rms_before =
      committed_count_ > 0 ? std::sqrt(committed_score_squares_ / committed_count_) : 0.0;
  std::vector<int64_t> rest;
  CommitPath(BestRecentFrame(t), t, &rest);
  // Trailing beats weaker than half the committed beats' RMS local score are dropped (librosa
  // trims weak beats at the end).
  while (!rest.empty() && local_score_[Slot(rest.back())] <= 0.5 * rms_before) rest.pop_back();
  committed->insert(committed->end(), rest.begin(), rest.end());
}

}  // namespace bailando::audio
