// Prometheus metrics: counters, gauges read at scrape time, histograms with the quantile estimate
// the load generator and tests use, and a registry whose text exposition (format 0.0.4) is
// prometheus-cpp's (Debian's prometheus-cpp-dev: its data model and TextSerializer). The
// primitives stay here because they are lock-free (counters) or one short lock (histograms) on
// every model step, and because gauges are callbacks into their owners. Thread-safe.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace bailando::service {

// Monotonic count (events, frames).
class Counter {
 public:
  void Increment(uint64_t by = 1) { value_.fetch_add(by, std::memory_order_relaxed); }
  uint64_t value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<uint64_t> value_{0};
};

// Counters that differ by the value of one label (e.g. rejections by `reason`). Label values are
// created on first use and never removed (they must come from a small fixed set).
class CounterFamily {
 public:
  explicit CounterFamily(std::string label_name) : label_name_(std::move(label_name)) {}
  Counter& WithLabel(const std::string& value);
  const std::string& label_name() const { return label_name_; }
  std::map<std::string, uint64_t> Snapshot() const;

 private:
  std::string label_name_;
  mutable std::mutex mu_;
  std::map<std::string, std::unique_ptr<Counter>> counters_;
};

// Fixed-bucket histogram. Buckets are upper bounds (le), strictly increasing; +Inf is implicit.
class Histogram {
 public:
  explicit Histogram(std::vector<double> upper_bounds);
  void Observe(double value);

  struct Snapshot {
    std::vector<double> upper_bounds;
    std::vector<uint64_t> cumulative_counts;  // one per bound, then the +Inf bucket (= count)
    double sum = 0;
    uint64_t count = 0;
    // Linear interpolation within the bucket holding quantile q in [0, 1] (as Prometheus's
    // histogram_quantile does); NaN when empty.
    double Quantile(double q) const;
  };
  Snapshot snapshot() const;

 private:
  const std::vector<double> upper_bounds_;
  mutable std::mutex mu_;
  std::vector<uint64_t> bucket_counts_;  // non-cumulative, one per bound + one for +Inf
  double sum_ = 0;
  uint64_t count_ = 0;
};

// Bounds lo, lo*factor, ... (count of them), for latencies spanning orders of magnitude.
std::vector<double> ExponentialBuckets(double lo, double factor, int count);

// Owns metrics by name and renders them all in the Prometheus text format.
class MetricsRegistry {
 public:
  MetricsRegistry();
  ~MetricsRegistry();
  MetricsRegistry(const MetricsRegistry&) = delete;
  MetricsRegistry& operator=(const MetricsRegistry&) = delete;

  // Names must match [a-zA-Z_:][a-zA-Z0-9_:]* and be unique, help texts must be one line without
  // backslashes (checked; violations abort at registration, which happens at start-up only).
  Counter& AddCounter(const std::string& name, const std::string& help);
  CounterFamily& AddCounterFamily(const std::string& name, const std::string& help,
                                  const std::string& label_name);
  Histogram& AddHistogram(const std::string& name, const std::string& help,
                          std::vector<double> upper_bounds);
  // A gauge read at scrape time (e.g. the admission controller's current counts).
  void AddGauge(const std::string& name, const std::string& help, std::function<double()> read);
  // Gauges that differ by the value of one label, all read at scrape time (label value -> value).
  void AddGaugeFamily(const std::string& name, const std::string& help,
                      const std::string& label_name,
                      std::function<std::map<std::string, double>()> read);

  std::string RenderText() const;

 private:
  enum class EntryKind { kCounter, kCounterFamily, kHistogram, kGauge, kGaugeFamily };
  struct Entry;
  // With mu_ held: a new entry, after checking that `name` is a valid, unused metric name and
  // `help` one line (a programming error aborts).
  Entry& AddEntryLocked(EntryKind kind, const std::string& name, const std::string& help);

  mutable std::mutex mu_;
  std::vector<std::unique_ptr<Entry>> entries_;
};

}  // namespace bailando::service
