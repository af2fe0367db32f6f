// Prometheus primitives and text exposition.
#include "service/metrics.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"

namespace bailando::service {

Counter& CounterFamily::WithLabel(const std::string& value) {
  std::lock_guard<std::mutex> lock(mu_);
  auto& slot = counters_[value];
  if (!slot) slot = std::make_unique<Counter>();
  return *slot;
}

std::map<std::string, uint64_t> CounterFamily::Snapshot() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::map<std::string, uint64_t> out;
  for (const auto& [label, counter] : counters_) out[label] = counter->value();
  return out;
}

Histogram::Histogram(std::vector<double> upper_bounds)
    : upper_bounds_(std::move(upper_bounds)), bucket_counts_(upper_bounds_.size() + 1, 0) {
  for (size_t i = 1; i < upper_bounds_.size(); ++i) {
    if (!(upper_bounds_[i] > upper_bounds_[i - 1])) {
      std::cerr << "Histogram: bucket bounds must be strictly increasing\n";
      std::abort();
    }
  }
}

void Histogram::Observe(double value) {
  size_t bucket = 0;
  while (bucket < upper_bounds_.size() && value > upper_bounds_[bucket]) ++bucket;
  std::lock_guard<std::mutex> lock(mu_);
  ++bucket_counts_[bucket];
  sum_ += value;
  ++count_;
}

Histogram::Snapshot Histogram::snapshot() const {
  Snapshot s;
  s.upper_bounds = upper_bounds_;
  std::lock_guard<std::mutex> lock(mu_);
  uint64_t running = 0;
  for (size_t i = 0; i < bucket_counts_.size(); ++i) {
    running += bucket_counts_[i];
    s.cumulative_counts.push_back(running);
  }
  s.sum = sum_;
  s.count = count_;
  return s;
}

double Histogram::Snapshot::Quantile(double q) const {
  if (count == 0) return std::numeric_limits<double>::quiet_NaN();
  const double rank = q * static_cast<double>(count);
  for (size_t i = 0; i < cumulative_counts.size(); ++i) {
    if (static_cast<double>(cumulative_counts[i]) < rank) continue;
    if (i == upper_bounds.size()) {  // +Inf bucket: the best bound we know is the last finite one
      return upper_bounds.empty() ? std::numeric_limits<double>::quiet_NaN() : upper_bounds.back();
    }
    const double lo = i == 0 ? 0.0 : upper_bounds[i - 1];
    const double below = i == 0 ? 0.0 : static_cast<double>(cumulative_counts[i - 1]);
    const double in_bucket = static_cast<double>(cumulative_counts[i]) - below;
    if (in_bucket <= 0) return upper_bounds[i];
    return lo + (upper_bounds[i] - lo) * (rank - below) / in_bucket;
  }
  return upper_bounds.empty() ? std::numeric_limits<double>::quiet_NaN() : upper_bounds.back();
}

std::vector<double> ExponentialBuckets(double lo, double factor, int count) {
  std::vector<double> bounds;
  double bound = lo;
  for (int i = 0; i < count; ++i, bound *= factor) bounds.push_back(bound);
  return bounds;
}

std::string FormatMetricValue(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "+Inf" : "-Inf";
  if (value == std::floor(value) && std::fabs(value) < 1e15) {
    return absl::StrCat(static_cast<int64_t>(value));
  }
  char buffer[32];
  for (int precision = 6; precision <= 17; ++precision) {  // shortest form that round-trips
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

struct MetricsRegistry::Entry {
  enum class Kind { kCounter, kCounterFamily, kHistogram, kGauge } kind;
  std::string name;
  std::string help;
  std::unique_ptr<Counter> counter;
  std::unique_ptr<CounterFamily> family;
  std::unique_ptr<Histogram> histogram;
  std::function<double()> gauge;
};

MetricsRegistry::MetricsRegistry() = default;
MetricsRegistry::~MetricsRegistry() = default;

namespace {

bool ValidMetricName(const std::string& name) {
  if (name.empty()) return false;
  for (size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':';
    const bool digit = c >= '0' && c <= '9';
    if (!(alpha || (i > 0 && digit))) return false;
  }
  return true;
}

// Label values escape backslash, double quote and newline; HELP text escapes backslash and newline.
std::string EscapeLabelValue(const std::string& v) {
  return absl::StrReplaceAll(v, {{"\\", "\\\\"}, {"\"", "\\\""}, {"\n", "\\n"}});
}
std::string EscapeHelp(const std::string& v) {
  return absl::StrReplaceAll(v, {{"\\", "\\\\"}, {"\n", "\\n"}});
}

}  // namespace

void MetricsRegistry::CheckNewName(const std::string& name) const {
  bool ok = ValidMetricName(name);
  for (const auto& e : entries_) ok = ok && e->name != name;
  if (!ok) {
    std::cerr << "MetricsRegistry: invalid or duplicate metric name '" << name << "'\n";
    std::abort();
  }
}

Counter& MetricsRegistry::AddCounter(const std::string& name, const std::string& help) {
  std::lock_guard<std::mutex> lock(mu_);
  CheckNewName(name);
  auto e = std::make_unique<Entry>();
  e->kind = Entry::Kind::kCounter;
  e->name = name;
  e->help = help;
  e->counter = std::make_unique<Counter>();
  Counter& ref = *e->counter;
  entries_.push_back(std::move(e));
  return ref;
}

CounterFamily& MetricsRegistry::AddCounterFamily(const std::string& name, const std::string& help,
                                                 const std::string& label_name) {
  std::lock_guard<std::mutex> lock(mu_);
  CheckNewName(name);
  auto e = std::make_unique<Entry>();
  e->kind = Entry::Kind::kCounterFamily;
  e->name = name;
  e->help = help;
  e->family = std::make_unique<CounterFamily>(label_name);
  CounterFamily& ref = *e->family;
  entries_.push_back(std::move(e));
  return ref;
}

Histogram& MetricsRegistry::AddHistogram(const std::string& name, const std::string& help,
                                         std::vector<double> upper_bounds) {
  std::lock_guard<std::mutex> lock(mu_);
  CheckNewName(name);
  auto e = std::make_unique<Entry>();
  e->kind = Entry::Kind::kHistogram;
  e->name = name;
  e->help = help;
  e->histogram = std::make_unique<Histogram>(std::move(upper_bounds));
  Histogram& ref = *e->histogram;
  entries_.push_back(std::move(e));
  return ref;
}

void MetricsRegistry::AddGauge(const std::string& name, const std::string& help,
                               std::function<double()> read) {
  std::lock_guard<std::mutex> lock(mu_);
  CheckNewName(name);
  auto e = std::make_unique<Entry>();
  e->kind = Entry::Kind::kGauge;
  e->name = name;
  e->help = help;
  e->gauge = std::move(read);
  entries_.push_back(std::move(e));
}

std::string MetricsRegistry::RenderText() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::string out;
  for (const auto& e : entries_) {
    const char* type = "gauge";
    if (e->kind == Entry::Kind::kCounter || e->kind == Entry::Kind::kCounterFamily)
      type = "counter";
    if (e->kind == Entry::Kind::kHistogram) type = "histogram";
    absl::StrAppend(&out, "# HELP ", e->name, " ", EscapeHelp(e->help), "\n# TYPE ", e->name, " ",
                    type, "\n");
    switch (e->kind) {
      case Entry::Kind::kCounter:
        absl::StrAppend(&out, e->name, " ", e->counter->value(), "\n");
        break;
      case Entry::Kind::kCounterFamily:
        for (const auto& [label, value] : e->family->Snapshot()) {
          absl::StrAppend(&out, e->name, "{", e->family->label_name(), "=\"",
                          EscapeLabelValue(label), "\"} ", value, "\n");
        }
        break;
      case Entry::Kind::kGauge:
        absl::StrAppend(&out, e->name, " ", FormatMetricValue(e->gauge()), "\n");
        break;
      case Entry::Kind::kHistogram: {
        const Histogram::Snapshot s = e->histogram->snapshot();
        for (size_t i = 0; i < s.cumulative_counts.size(); ++i) {
          const std::string le =
              i < s.upper_bounds.size() ? FormatMetricValue(s.upper_bounds[i]) : "+Inf";
          absl::StrAppend(&out, e->name, "_bucket{le=\"", le, "\"} ", s.cumulative_counts[i], "\n");
        }
        absl::StrAppend(&out, e->name, "_sum ", FormatMetricValue(s.sum), "\n", e->name, "_count ",
                        s.count, "\n");
        break;
      }
    }
  }
  return out;
}

}  // namespace bailando::service
