// Prometheus primitives: counting, bucketing, quantiles, and the exact text prometheus-cpp
// writes for them.
#include "service/observability/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

namespace bailando::service {
namespace {

TEST(MetricsTest, HistogramBucketsAreCumulativeAndBoundsInclusive) {
  Histogram h({1, 2, 4});
  for (double v : {0.5, 1.0, 1.5, 4.0, 9.0}) h.Observe(v);
  const Histogram::Snapshot s = h.snapshot();
  EXPECT_EQ(s.cumulative_counts, (std::vector<uint64_t>{2, 3, 4, 5}));
  EXPECT_EQ(s.count, 5u);
  EXPECT_DOUBLE_EQ(s.sum, 16.0);
}

TEST(MetricsTest, QuantileInterpolatesWithinTheBucket) {
  Histogram h({1, 2, 4});
  EXPECT_TRUE(std::isnan(h.snapshot().Quantile(0.5)));
  for (int i = 0; i < 10; ++i) h.Observe(1.5);  // all in (1, 2]
  EXPECT_DOUBLE_EQ(h.snapshot().Quantile(0.5), 1.5);
  EXPECT_DOUBLE_EQ(h.snapshot().Quantile(1.0), 2.0);
  h.Observe(100);  // +Inf bucket: reported as the largest finite bound
  EXPECT_DOUBLE_EQ(h.snapshot().Quantile(1.0), 4.0);
}

TEST(MetricsTest, CountersAreThreadSafe) {
  Counter c;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) c.Increment();
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(c.value(), 40000u);
}

TEST(MetricsTest, RendersTheTextExpositionFormat) {
  MetricsRegistry registry;
  registry.AddCounter("requests_total", "Requests.").Increment(3);
  CounterFamily& by_reason =
      registry.AddCounterFamily("rejections_total", "Rejected \"x\".", "reason");
  by_reason.WithLabel("queue_full").Increment();
  by_reason.WithLabel("a\"b").Increment(2);
  registry.AddGauge("active", "Active now.", [] { return 2.5; });
  Histogram& h = registry.AddHistogram("latency_seconds", "Latency.", {0.005, 0.1});
  h.Observe(0.0009765625);  // binary fractions: the sum is exact
  h.Observe(0.0625);
  h.Observe(0.5);
  EXPECT_EQ(registry.RenderText(),
            "# HELP requests_total Requests.\n"
            "# TYPE requests_total counter\n"
            "requests_total 3\n"
            "# HELP rejections_total Rejected \"x\".\n"
            "# TYPE rejections_total counter\n"
            "rejections_total{reason=\"a\\\"b\"} 2\n"
            "rejections_total{reason=\"queue_full\"} 1\n"
            "# HELP active Active now.\n"
            "# TYPE active gauge\n"
            "active 2.5\n"
            "# HELP latency_seconds Latency.\n"
            "# TYPE latency_seconds histogram\n"
            "latency_seconds_count 3\n"
            "latency_seconds_sum 0.5634765625\n"
            "latency_seconds_bucket{le=\"0.005\"} 1\n"
            "latency_seconds_bucket{le=\"0.1\"} 2\n"
            "latency_seconds_bucket{le=\"+Inf\"} 3\n");
}

TEST(MetricsTest, ExponentialBucketsMultiply) {
  EXPECT_EQ(ExponentialBuckets(0.5, 2, 3), (std::vector<double>{0.5, 1, 2}));
}

TEST(MetricsDeathTest, DuplicateOrInvalidNamesAbort) {
  MetricsRegistry registry;
  registry.AddCounter("x_total", "x");
  EXPECT_DEATH(registry.AddCounter("x_total", "again"), "duplicate");
  EXPECT_DEATH(registry.AddCounter("9bad", "bad"), "invalid");
  // prometheus-cpp 1.0.1 writes HELP text as given: a newline would end the line early.
  EXPECT_DEATH(registry.AddCounter("y_total", "two\nlines"), "one line");
}

}  // namespace
}  // namespace bailando::service
