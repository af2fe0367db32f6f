// Prometheus primitives and text exposition.
#include "service/observability/metrics.h"

#include <prometheus/client_metric.h>
#include <prometheus/metric_family.h>
#include <prometheus/text_serializer.h>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <limits>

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

struct MetricsRegistry::Entry {
  EntryKind kind;
  std::string name;
  std::string help;
  std::unique_ptr<Counter> counter;
  std::unique_ptr<CounterFamily> family;
  std::unique_ptr<Histogram> histogram;
  std::function<double()> gauge;
  std::string gauge_label;  // kGaugeFamily
  std::function<std::map<std::string, double>()> gauge_family;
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

}  // namespace

MetricsRegistry::Entry& MetricsRegistry::AddEntryLocked(EntryKind kind, const std::string& name,
                                                        const std::string& help) {
  bool ok = ValidMetricName(name);
  for (const auto& e : entries_) ok = ok && e->name != name;
  if (!ok) {
    std::cerr << "MetricsRegistry: invalid or duplicate metric name '" << name << "'\n";
    std::abort();
  }
  // prometheus-cpp 1.0.1 writes HELP as given, unescaped.
  if (help.find_first_of("\\\n") != std::string::npos) {
    std::cerr << "MetricsRegistry: the help text of '" << name
              << "' must be one line without backslashes\n";
    std::abort();
  }
  auto e = std::make_unique<Entry>();
  e->kind = kind;
  e->name = name;
  e->help = help;
  entries_.push_back(std::move(e));
  return *entries_.back();
}

Counter& MetricsRegistry::AddCounter(const std::string& name, const std::string& help) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = AddEntryLocked(EntryKind::kCounter, name, help);
  e.counter = std::make_unique<Counter>();
  return *e.counter;
}

CounterFamily& MetricsRegistry::AddCounterFamily(const std::string& name, const std::string& help,
                                                 const std::string& label_name) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = AddEntryLocked(EntryKind::kCounterFamily, name, help);
  e.family = std::make_unique<CounterFamily>(label_name);
  return *e.family;
}

Histogram& MetricsRegistry::AddHistogram(const std::string& name, const std::string& help,
                                         std::vector<double> upper_bounds) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = AddEntryLocked(EntryKind::kHistogram, name, help);
  e.histogram = std::make_unique<Histogram>(std::move(upper_bounds));
  return *e.histogram;
}

void MetricsRegistry::AddGauge(const std::string& name, const std::string& help,
                               std::function<double()> read) {
  std::lock_guard<std::mutex> lock(mu_);
  AddEntryLocked(EntryKind::kGauge, name, help).gauge = std::move(read);
}

void MetricsRegistry::AddGaugeFamily(const std::string& name, const std::string& help,
                                     const std::string& label_name,
                                     std::function<std::map<std::string, double>()> read) {
  std::lock_guard<std::mutex> lock(mu_);
  Entry& e = AddEntryLocked(EntryKind::kGaugeFamily, name, help);
  e.gauge_label = label_name;
  e.gauge_family = std::move(read);
}

namespace {

prometheus::ClientMetric Sample(double value, prometheus::MetricType type) {
  prometheus::ClientMetric metric;
  if (type == prometheus::MetricType::Counter) {
    metric.counter.value = value;
  } else {
    metric.gauge.value = value;
  }
  return metric;
}

prometheus::ClientMetric HistogramSample(const Histogram::Snapshot& s) {
  prometheus::ClientMetric metric;
  metric.histogram.sample_count = s.count;
  metric.histogram.sample_sum = s.sum;
  for (size_t i = 0; i < s.cumulative_counts.size(); ++i) {
    const double bound =
        i < s.upper_bounds.size() ? s.upper_bounds[i] : std::numeric_limits<double>::infinity();
    metric.histogram.bucket.push_back({s.cumulative_counts[i], bound});
  }
  return metric;
}

}  // namespace

// The metrics as prometheus-cpp's data model, written by its TextSerializer (format 0.0.4:
// escaping, number formatting and layout are the library's).
std::string MetricsRegistry::RenderText() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<prometheus::MetricFamily> families;
  for (const auto& e : entries_) {
    prometheus::MetricFamily family;
    family.name = e->name;
    family.help = e->help;
    switch (e->kind) {
      case EntryKind::kCounter:
        family.type = prometheus::MetricType::Counter;
        family.metric.push_back(
            Sample(static_cast<double>(e->counter->value()), prometheus::MetricType::Counter));
        break;
      case EntryKind::kCounterFamily:
        family.type = prometheus::MetricType::Counter;
        for (const auto& [label, value] : e->family->Snapshot()) {
          prometheus::ClientMetric metric =
              Sample(static_cast<double>(value), prometheus::MetricType::Counter);
          metric.label.push_back({e->family->label_name(), label});
          family.metric.push_back(std::move(metric));
        }
        break;
      case EntryKind::kGauge:
        family.type = prometheus::MetricType::Gauge;
        family.metric.push_back(Sample(e->gauge(), prometheus::MetricType::Gauge));
        break;
      case EntryKind::kGaugeFamily:
        family.type = prometheus::MetricType::Gauge;
        for (const auto& [label, value] : e->gauge_family()) {
          prometheus::ClientMetric metric = Sample(value, prometheus::MetricType::Gauge);
          metric.label.push_back({e->gauge_label, label});
          family.metric.push_back(std::move(metric));
        }
        break;
      case EntryKind::kHistogram:
        family.type = prometheus::MetricType::Histogram;
        family.metric.push_back(HistogramSample(e->histogram->snapshot()));
        break;
    }
    families.push_back(std::move(family));
  }
  return prometheus::TextSerializer().Serialize(families);
}

}  // namespace bailando::service
