// Online beat tracking on a live onset envelope: librosa 0.8.1's beat_track (Ellis' dynamic
// programme) run forward only. What it changes and why (docs/music-frontend.md, "Live input"):
//  - the tempo comes from an exponential average (time constant kTempoTimeConstantSeconds) of
//    the trailing autocorrelation window, not the whole song's mean, so it follows tempo changes;
//  - onsets are normalised by their running standard deviation, not the song's;
//  - the local score's Gaussian (sigma = period / 32 frames) is cut at period / 8 frames, where it
//    is below e^-8, so a frame's score needs only that many later frames;
//  - when the period changes, the uncommitted frames' scores are computed again with it;
//  - beats are committed with a fixed lag of one beat period: each frame the DP backtracks from
//    its best frame of the last period, and path beats at least a period old are final (none in
//    the first half tempo window, 4 s, while the tempo is still a guess).
// Memory: rings of kHistoryFrames scores; it never grows with the stream.
#pragma once

#include <cstdint>
#include <vector>

#include "core/audio/beat_track.h"
#include "core/audio/tempogram.h"

namespace bailando::audio {

class OnlineBeatTracker {
 public:
  static constexpr double kTempoTimeConstantSeconds = 30.0;
  static constexpr int64_t kHistoryFrames = 4096;

  OnlineBeatTracker(const TempoConfig& config, double tightness);

  // The onset strength of the next frame (frames count from 0). Appends the beat frames this
  // frame makes final to *committed (ascending, each after every earlier commit).
  void Push(float onset, std::vector<int64_t>* committed);
  // No more frames: commits the rest of the last path, less trailing beats weaker than half the
  // RMS local score of the committed beats (librosa's trim at the end).
  void Finish(std::vector<int64_t>* committed);

  double bpm() const { return bpm_; }
  // Whether the newest frame is the end of the best path so far, at least half a period after the
  // previous such frame: the live stand-in for the feature's beat column at that frame.
  bool newest_frame_is_beat() const { return newest_is_beat_; }

 private:
  static size_t Slot(int64_t frame) { return static_cast<size_t>(frame % kHistoryFrames); }
  void UpdateTempo(float onset);
  void Rescore();  // after a period change
  // Frame i's local score from the normalised onsets up to frame `last`, then the DP there.
  void ScoreFrame(int64_t i, int64_t last);
  int64_t BestRecentFrame(int64_t i) const;  // the best path end among the last period's frames
  // Commits the path ending at `end`: its beats after the last commit, up to `latest_allowed`.
  void CommitPath(int64_t end, int64_t latest_allowed, std::vector<int64_t>* committed);

  const TempoConfig config_;
  const double tightness_;
  const double tempo_decay_;  // per frame

  // Tempo: the trailing onsets and the averaged autocorrelation.
  std::vector<float> recent_onsets_;  // (window,) oldest first
  AutocorrelationColumn autocorrelation_;
  std::vector<double> column_;
  std::vector<double> decayed_sum_, mean_autocorrelation_;  // (window,)
  double decayed_count_ = 0;
  bool any_onset_ = false;
  double bpm_ = 0;
  int64_t period_ = 0;
  std::vector<double> kernel_, weights_;  // for period_

  // Running normalisation (Welford) and the DP's rings.
  int64_t frames_ = 0;
  double mean_ = 0, m2_ = 0;
  std::vector<double> normalized_, local_score_, cumulative_;
  std::vector<int64_t> backlink_;
  int64_t next_scored_ = 0;  // the next frame whose local score is due
  double max_local_score_ = 0;
  bool first_beat_ = true;

  int64_t last_committed_ = -1;
  int64_t last_newest_beat_ = -1;
  bool newest_is_beat_ = false;
  double committed_score_squares_ = 0;
  int64_t committed_count_ = 0;
};

}  // namespace bailando::audio
