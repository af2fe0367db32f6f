// Server configuration: validation ranges, printing, flags and their BAILANDO_* environment twins.
#include "service/config/server_config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "absl/flags/flag.h"
#include "absl/flags/reflection.h"
#include "service/config/server_flags.h"
#include "service/rpc/status_util.h"

namespace bailando::service {
namespace {

ServerConfig Valid() {
  ServerConfig config;
  config.model_dir = "/models/tiny";
  return config;
}

TEST(ServerConfigTest, DefaultsWithAModelDirAreValid) {
  EXPECT_TRUE(Valid().Validate().ok());
  EXPECT_EQ(ServerConfig().Validate().code(), absl::StatusCode::kInvalidArgument);  // no model_dir
}

TEST(ServerConfigTest, OutOfRangeKnobsAreNamed) {
  ServerConfig c = Valid();
  c.scheduler.max_batch = 0;
  EXPECT_NE(c.Validate().message().find("max_batch = 0"), std::string::npos);
  c = Valid();
  c.scheduler.model_threads = 0;
  EXPECT_NE(c.Validate().message().find("model_threads"), std::string::npos);
  c = Valid();
  c.scheduler.max_queue_delay = absl::Milliseconds(-1);
  EXPECT_NE(c.Validate().message().find("max_queue_delay"), std::string::npos);
  c = Valid();
  c.max_audio_seconds = 0;
  EXPECT_NE(c.Validate().message().find("max_audio_seconds"), std::string::npos);
  c = Valid();
  c.scheduler.first_frame_batch = -1;
  EXPECT_NE(c.Validate().message().find("first_frame_batch"), std::string::npos);
  c = Valid();
  c.outbox_messages = 0;
  EXPECT_NE(c.Validate().message().find("outbox_messages"), std::string::npos);
}

// One range check (service/config/range_check.h) words every setting's message alike, integers and
// durations, the server's and the scheduler's.
TEST(ServerConfigTest, EveryRangeMessageHasOneForm) {
  ServerConfig c = Valid();
  c.scheduler.worker_nice = 20;
  EXPECT_EQ(c.Validate().message(), "server config: worker_nice = 20 is outside [0, 19]");
  c = Valid();
  c.http_threads = 0;
  EXPECT_EQ(c.Validate().message(), "server config: http_threads = 0 is outside [1, 4096]");
  c = Valid();
  c.scheduler.max_queue_delay = absl::Seconds(11);
  EXPECT_EQ(c.Validate().message(), "server config: max_queue_delay = 11s is outside [0, 10s]");
  c = Valid();
  c.model_poll_interval = absl::Seconds(-1);
  EXPECT_EQ(c.Validate().message(), "server config: model_poll_interval = -1s is outside [0, 24h]");
  c = Valid();
  c.max_live_duration = absl::Milliseconds(5);
  EXPECT_EQ(c.Validate().message(),
            "server config: max_live_duration = 5ms is outside [10ms, 168h]");
}

// deploy/k8s/deployment.yaml: the pod's memory limit holds the full-size model's measured peak
// (1085 MiB with 8 streams, docs/deployment.md), a long song's featurisation (110 MiB) and the
// whole input budget; the manifest's budget is the server's default.
TEST(ServerConfigTest, TheKubernetesMemoryLimitHoldsTheInputBudget) {
  const std::string path = std::string(BAILANDO_SOURCE_DIR) + "/deploy/k8s/deployment.yaml";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot read " << path;
  std::stringstream text;
  text << in.rdbuf();
  const std::string manifest = text.str();
  std::smatch limit, budget;
  ASSERT_TRUE(std::regex_search(manifest, limit,
                                std::regex(R"(limits:\s*\n\s*cpu:[^\n]*\n\s*memory:\s*(\d+)Gi)")))
      << "no memory limit in Gi under resources.limits in " << path;
  ASSERT_TRUE(std::regex_search(
      manifest, budget, std::regex(R"re(BAILANDO_MAX_BUFFERED_BYTES\s*\n\s*value:\s*"(\d+)")re")))
      << "no BAILANDO_MAX_BUFFERED_BYTES in " << path;
  const int64_t limit_mib = std::stoll(limit[1]) * 1024;
  const int64_t budget_bytes = std::stoll(budget[1]);
  EXPECT_EQ(budget_bytes, ServerConfig{}.max_buffered_bytes);
  constexpr int64_t kMeasuredPeakMib = 1085, kFeaturizeMib = 110;
  EXPECT_LE(kMeasuredPeakMib + kFeaturizeMib + (budget_bytes >> 20), limit_mib);
}

TEST(ServerConfigTest, MaxLiveDurationIsLongAndBounded) {
  ServerConfig c = Valid();
  EXPECT_EQ(c.max_live_duration, absl::Hours(4));
  EXPECT_NE(c.ToString().find("max_live_duration=4h\n"), std::string::npos) << c.ToString();
  c.max_live_duration = absl::Hours(7 * 24);  // longer than the other limits' 24 h
  EXPECT_TRUE(c.Validate().ok()) << c.Validate();
  for (const absl::Duration bad :
       {absl::Milliseconds(9), absl::Hours(7 * 24 + 1), absl::ZeroDuration()}) {
    c.max_live_duration = bad;
    const absl::Status status = c.Validate();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << absl::FormatDuration(bad);
    EXPECT_NE(status.message().find("max_live_duration"), std::string::npos) << status;
  }
}

TEST(ServerConfigTest, PrecisionIsAPrecisionNameOrEmpty) {
  ServerConfig c = Valid();
  EXPECT_EQ(c.precision, "") << "the model config's default, else fp32";
  for (const char* name : {"fp32", "bf16", "int8"}) {
    c.precision = name;
    EXPECT_TRUE(c.Validate().ok()) << name << ": " << c.Validate();
    EXPECT_NE(c.ToString().find(std::string("precision=") + name + "\n"), std::string::npos);
  }
  c.precision = "fp16";
  const absl::Status bad = c.Validate();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("precision"), std::string::npos) << bad;
  EXPECT_NE(bad.message().find("fp16"), std::string::npos) << bad;
}

TEST(ServerConfigTest, TheLongestAudioKeepsResponsesUnderProtobufsLimit) {
  ServerConfig c;
  c.model_dir = "/models/tiny";
  c.max_audio_seconds = 20000;
  EXPECT_NE(c.Validate().message().find("2 GiB"), std::string::npos) << c.Validate();
  c.max_audio_seconds = 3 * 3600;
  EXPECT_TRUE(c.Validate().ok()) << c.Validate();
}

TEST(ServerConfigTest, MetricsListenOnLoopbackByDefault) {
  EXPECT_EQ(ServerConfig{}.metrics_address, "127.0.0.1:9090");
}

TEST(ServerConfigTest, ToStringListsEveryKnob) {
  const std::string text = Valid().ToString();
  for (const char* knob : {"listen_address=",        "metrics_address=",
                           "model_dir=/models/tiny", "max_batch=8",
                           "max_queue_delay=2ms",    "model_threads=1",
                           "first_frame_batch=1",    "first_frame_workers=1",
                           "worker_nice=10",         "intra_op_threads=0",
                           "featurize_threads=1",    "min_codes_per_chunk=16",
                           "max_active_streams=32",  "max_queued_streams=64",
                           "outbox_messages=8",      "drain_timeout=30s",
                           "max_message_bytes=",     "max_audio_bytes=",
                           "max_audio_seconds=600",  "max_decoded_samples=57600000",
                           "max_music_frames=4500",  "max_buffered_bytes=805306368"}) {
    EXPECT_NE(text.find(knob), std::string::npos) << knob;
  }
  EXPECT_NE(text.find("precision=(model config's, else fp32)\n"), std::string::npos) << text;
}

TEST(ServerFlagsTest, EveryFlagHasAnEnvironmentVariable) {
  EXPECT_EQ(EnvironmentVariableFor("max_batch"), "BAILANDO_MAX_BATCH");
  for (const std::string& name : ServerFlagNames()) {
    EXPECT_NE(absl::FindCommandLineFlag(name), nullptr) << name;
  }
}

TEST(ServerFlagsTest, EnvironmentSetsFlags) {
  absl::FlagSaver restore_flags_at_exit;
  setenv("BAILANDO_MAX_BATCH", "16", 1);
  setenv("BAILANDO_MAX_QUEUE_DELAY", "5ms", 1);
  setenv("BAILANDO_MODEL_DIR", "/m", 1);
  setenv("BAILANDO_METRICS_LISTEN", "", 1);
  setenv("BAILANDO_PRECISION", "int8", 1);
  setenv("BAILANDO_MAX_LIVE_DURATION", "90m", 1);
  ASSERT_TRUE(ApplyEnvironmentToFlags().ok());
  const ServerConfig config = ServerConfigFromFlags();
  EXPECT_EQ(config.max_live_duration, absl::Minutes(90));
  EXPECT_EQ(config.precision, "int8");
  EXPECT_EQ(config.scheduler.max_batch, 16);
  EXPECT_EQ(config.scheduler.max_queue_delay, absl::Milliseconds(5));
  EXPECT_EQ(config.model_dir, "/m");
  EXPECT_EQ(config.metrics_address, "");
  setenv("BAILANDO_MAX_BATCH", "many", 1);
  const absl::Status bad = ApplyEnvironmentToFlags();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("BAILANDO_MAX_BATCH='many'"), std::string::npos) << bad;
  for (const char* v :
       {"BAILANDO_MAX_BATCH", "BAILANDO_MAX_QUEUE_DELAY", "BAILANDO_MODEL_DIR",
        "BAILANDO_METRICS_LISTEN", "BAILANDO_PRECISION", "BAILANDO_MAX_LIVE_DURATION"}) {
    unsetenv(v);
  }
}

TEST(StatusUtilTest, CodesAndMessagesCarryOver) {
  const grpc::Status s = ToGrpcStatus(absl::InvalidArgumentError("options.shift = 40"));
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(), "options.shift = 40");
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
  EXPECT_EQ(ToGrpcStatus(absl::ResourceExhaustedError("x")).error_code(),
            grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(ToGrpcStatus(absl::UnavailableError("x")).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(ToGrpcStatus(absl::Status(static_cast<absl::StatusCode>(99), "odd")).error_code(),
            grpc::StatusCode::UNKNOWN);
}

}  // namespace
TEST(ServerFlagsTest, MaxStreamsPerTokenHasADefaultAFlagAndARange) {
  absl::FlagSaver restore_flags_at_exit;
  EXPECT_EQ(ServerConfig{}.max_streams_per_token, ServerConfig{}.max_active_streams);
  EXPECT_NE(Valid().ToString().find("max_streams_per_token=32\n"), std::string::npos);
  setenv("BAILANDO_MAX_STREAMS_PER_TOKEN", "3", 1);
  ASSERT_TRUE(ApplyEnvironmentToFlags().ok());
  unsetenv("BAILANDO_MAX_STREAMS_PER_TOKEN");
  EXPECT_EQ(ServerConfigFromFlags().max_streams_per_token, 3);
  ServerConfig c = Valid();
  c.max_streams_per_token = 0;  // no limit
  EXPECT_TRUE(c.Validate().ok()) << c.Validate();
  c.max_streams_per_token = -1;
  EXPECT_NE(c.Validate().message().find("max_streams_per_token"), std::string::npos);
}

}  // namespace bailando::service
