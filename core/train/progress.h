// Progress output of the trainers: one line per report with the step, the metrics, iterations and
// samples per second (over the last interval) and the time elapsed and left; plus the same numbers
// as JSON lines in the run's train_log.jsonl.
#pragma once

#include <chrono>
#include <cstdint>
#include <fstream>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace bailando::train {

using Metrics = std::vector<std::pair<std::string, double>>;

// "1h02m", "3m07s", "12.3s".
std::string FormatDuration(double seconds);

// Averages metrics over a reporting interval (names in first-seen order).
class MetricAccumulator {
 public:
  void Add(const Metrics& metrics);
  Metrics Average() const;
  void Clear();
  int64_t count() const { return count_; }

 private:
  std::vector<std::string> names_;
  std::vector<double> sums_;
  std::vector<int64_t> counts_;
  int64_t count_ = 0;
};

class ProgressMeter {
 public:
  // Steps [first_step, total_steps) will run; `unit` names a sample ("win", "clip").
  ProgressMeter(std::string label, int64_t first_step, int64_t total_steps, std::string unit,
                std::ostream* out);

  // Appends reports to `path` (train_log.jsonl; kept across resumes).
  void OpenLog(const std::string& path);

  // `step` steps are done (1-based count); `samples` were processed since the previous report.
  void Report(int64_t step, int64_t samples, const Metrics& metrics);
  // A free-form line (phase changes, evaluation).
  void Note(const std::string& text);

  double elapsed_seconds() const;

 private:
  using Clock = std::chrono::steady_clock;
  std::string label_, unit_;
  int64_t first_step_, total_steps_;
  std::ostream* out_;
  std::ofstream log_;
  Clock::time_point start_, last_;
  int64_t last_step_;
};

}  // namespace bailando::train
