// The incremental .npy writer: valid files numpy and core/common/npy.h read, nothing left behind
// on failure.
#include "client/npy_stream_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "core/common/npy.h"

namespace bailando::client {
namespace {

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/" + name + "_" + std::to_string(getpid()) + ".npy";
}

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

TEST(NpyStreamWriterTest, HeaderIsAFixed128ByteV1Header) {
  const std::string header = NpyFloat32Header({520, 24, 3});
  ASSERT_EQ(header.size(), 128u);
  EXPECT_EQ(header.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  EXPECT_EQ(header.back(), '\n');
  EXPECT_NE(header.find("'shape': (520, 24, 3)"), std::string::npos);
  EXPECT_NE(NpyFloat32Header({7}).find("'shape': (7,)"), std::string::npos);
}

TEST(NpyStreamWriterTest, RowsAppendedInPiecesReadBackWhole) {
  const std::string path = TempPath("joints");
  NpyStreamWriter writer;
  ASSERT_TRUE(writer.Open(path, {24, 3}).ok());
  std::vector<float> all;
  for (int chunk = 0; chunk < 3; ++chunk) {
    std::vector<float> values(8 * 72);
    for (size_t i = 0; i < values.size(); ++i)
      values[i] = static_cast<float>(chunk * 1000 + i) * 0.5f;
    ASSERT_TRUE(writer.Append(values).ok());
    all.insert(all.end(), values.begin(), values.end());
  }
  EXPECT_FALSE(Exists(path));  // only the .partial file exists until Close
  EXPECT_TRUE(Exists(path + ".partial"));
  ASSERT_TRUE(writer.Close().ok());
  EXPECT_FALSE(Exists(path + ".partial"));
  absl::StatusOr<NpyArray> read = ReadNpy(path);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->shape, (std::vector<int64_t>{24, 24, 3}));
  EXPECT_EQ(read->dtype, NpyDtype::kFloat32);
  EXPECT_EQ(read->ToFloat(), all);
  std::remove(path.c_str());
}

TEST(NpyStreamWriterTest, EmptyOutputIsAValidZeroRowArray) {
  const std::string path = TempPath("empty");
  NpyStreamWriter writer;
  ASSERT_TRUE(writer.Open(path, {24, 3}).ok());
  ASSERT_TRUE(writer.Close().ok());
  absl::StatusOr<NpyArray> read = ReadNpy(path);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->shape, (std::vector<int64_t>{0, 24, 3}));
  std::remove(path.c_str());
}

TEST(NpyStreamWriterTest, PartialRowsAreRejectedAndAbortLeavesNothing) {
  const std::string path = TempPath("aborted");
  {
    NpyStreamWriter writer;
    ASSERT_TRUE(writer.Open(path, {24, 3}).ok());
    EXPECT_EQ(writer.Append(std::vector<float>(71)).code(), absl::StatusCode::kInvalidArgument);
    ASSERT_TRUE(writer.Append(std::vector<float>(72)).ok());
    writer.Abort();
  }
  EXPECT_FALSE(Exists(path));
  EXPECT_FALSE(Exists(path + ".partial"));
  {
    NpyStreamWriter destroyed_unclosed;
    ASSERT_TRUE(destroyed_unclosed.Open(path, {3}).ok());
  }
  EXPECT_FALSE(Exists(path + ".partial"));
}

TEST(NpyStreamWriterTest, UnwritableDirectoryIsAnError) {
  NpyStreamWriter writer;
  EXPECT_FALSE(writer.Open("/nonexistent-dir/x.npy", {3}).ok());
}

}  // namespace
}  // namespace bailando::client
