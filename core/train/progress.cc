// Progress lines and the JSON-lines training log.
#include "core/train/progress.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "nlohmann/json.hpp"

namespace bailando::train {

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60) return absl::StrFormat("%.1fs", seconds);
  const int64_t s = static_cast<int64_t>(std::llround(seconds));
  if (s < 3600) return absl::StrFormat("%dm%02ds", s / 60, s % 60);
  return absl::StrFormat("%dh%02dm", s / 3600, (s % 3600) / 60);
}

void MetricAccumulator::Add(const Metrics& metrics) {
  for (const auto& [name, value] : metrics) {
    size_t i = 0;
    while (i < names_.size() && names_[i] != name) ++i;
    if (i == names_.size()) {
      names_.push_back(name);
      sums_.push_back(0);
      counts_.push_back(0);
    }
    sums_[i] += value;
    counts_[i] += 1;
  }
  ++count_;
}

Metrics MetricAccumulator::Average() const {
  Metrics out;
  for (size_t i = 0; i < names_.size(); ++i) {
    out.emplace_back(names_[i], counts_[i] > 0 ? sums_[i] / static_cast<double>(counts_[i]) : NAN);
  }
  return out;
}

void MetricAccumulator::Clear() {
  names_.clear();
  sums_.clear();
  counts_.clear();
  count_ = 0;
}

ProgressMeter::ProgressMeter(std::string label, int64_t first_step, int64_t total_steps,
                             std::string unit, std::ostream* out)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      first_step_(first_step),
      total_steps_(total_steps),
      out_(out),
      start_(Clock::now()),
      last_(start_),
      last_step_(first_step) {}

void ProgressMeter::OpenLog(const std::string& path) { log_.open(path, std::ios::app); }

double ProgressMeter::elapsed_seconds() const {
  return std::chrono::duration<double>(Clock::now() - start_).count();
}

void ProgressMeter::Report(int64_t step, int64_t samples, const Metrics& metrics) {
  const Clock::time_point now = Clock::now();
  const double interval = std::chrono::duration<double>(now - last_).count();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const int64_t steps = step - last_step_;
  const double rate = interval > 0 ? static_cast<double>(steps) / interval : 0.0;
  const double sample_rate = interval > 0 ? static_cast<double>(samples) / interval : 0.0;
  // ETA from the average rate of this run (steady once the first interval has passed).
  const double done_here = static_cast<double>(step - first_step_);
  const double eta =
      done_here > 0 ? elapsed / done_here * static_cast<double>(total_steps_ - step) : NAN;
  if (out_ != nullptr) {
    std::string line = absl::StrFormat(
        "[%s] %*d/%d (%5.1f%%)", label_, static_cast<int>(std::to_string(total_steps_).size()),
        step, total_steps_, 100.0 * static_cast<double>(step) / static_cast<double>(total_steps_));
    for (const auto& [name, value] : metrics)
      absl::StrAppend(&line, " ", name, " ", absl::StrFormat("%.5g", value));
    absl::StrAppend(
        &line, absl::StrFormat(" | %.2f it/s %.1f %s/s | %s elapsed, ETA %s", rate, sample_rate,
                               unit_, FormatDuration(elapsed), FormatDuration(eta)));
    *out_ << line << std::endl;
  }
  if (log_.is_open()) {
    nlohmann::json row = {{"step", step}, {"elapsed_seconds", elapsed}, {"it_per_second", rate}};
    for (const auto& [name, value] : metrics)
      row[name] = std::isfinite(value) ? nlohmann::json(value) : nlohmann::json();
    log_ << row.dump() << "\n";
    log_.flush();
  }
  last_ = now;
  last_step_ = step;
}

void ProgressMeter::Note(const std::string& text) {
  if (out_ != nullptr) *out_ << "[" << label_ << "] " << text << std::endl;
  if (log_.is_open()) {
    log_ << nlohmann::json({{"note", text}, {"elapsed_seconds", elapsed_seconds()}}).dump() << "\n";
    log_.flush();
  }
}

}  // namespace bailando::train
