// The incremental .npy writer: valid files that core/common/npy.h (and numpy) read, nothing at
// the path before Close(), nothing left behind on failure.
#include "core/common/npy_stream_writer.h"

#include <filesystem>

#include "core/common/npy.h"
#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

using ::bailando::testing::PathExists;
using ::bailando::testing::StatusIs;
using ::bailando::testing::TempDir;

// Files in `dir` other than `keep`: temporaries must not outlive the writer.
int StrayFiles(const TempDir& dir, const std::string& keep = "") {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) {
    if (entry.path().filename() != keep) ++n;
  }
  return n;
}

TEST(NpyStreamWriterTest, TheHeaderIsAFixed128ByteV1Header) {
  const std::string header = NpyHeader(NpyDtype::kFloat32, {520, 24, 3}, 128);
  ASSERT_EQ(header.size(), 128u);
  EXPECT_EQ(header.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  EXPECT_EQ(header.back(), '\n');
  EXPECT_NE(header.find("'shape': (520, 24, 3)"), std::string::npos);
  EXPECT_NE(NpyHeader(NpyDtype::kFloat32, {7}).find("'shape': (7,)"), std::string::npos);
}

TEST(NpyStreamWriterTest, RowsAppendedInPiecesReadBackWhole) {
  TempDir dir("npy-stream");
  const std::string path = dir.File("joints.npy");
  NpyStreamWriter writer;
  ASSERT_OK(writer.Open(path, {24, 3}));
  std::vector<float> all;
  for (int chunk = 0; chunk < 3; ++chunk) {
    std::vector<float> values(8 * 72);
    for (size_t i = 0; i < values.size(); ++i) {
      values[i] = static_cast<float>(chunk * 1000 + i) * 0.5f;
    }
    ASSERT_OK(writer.Append(values));
    all.insert(all.end(), values.begin(), values.end());
  }
  EXPECT_FALSE(PathExists(path)) << "nothing at the path until Close";
  ASSERT_OK(writer.Close());
  EXPECT_EQ(StrayFiles(dir, "joints.npy"), 0);
  ASSERT_OK_AND_ASSIGN(const NpyArray read, ReadNpy(path));
  EXPECT_EQ(read.shape, (std::vector<int64_t>{24, 24, 3}));
  EXPECT_EQ(read.dtype, NpyDtype::kFloat32);
  EXPECT_EQ(read.ToFloat(), all);
}

TEST(NpyStreamWriterTest, EmptyOutputIsAValidZeroRowArray) {
  TempDir dir("npy-stream");
  const std::string path = dir.File("empty.npy");
  NpyStreamWriter writer;
  ASSERT_OK(writer.Open(path, {24, 3}));
  ASSERT_OK(writer.Close());
  ASSERT_OK_AND_ASSIGN(const NpyArray read, ReadNpy(path));
  EXPECT_EQ(read.shape, (std::vector<int64_t>{0, 24, 3}));
}

TEST(NpyStreamWriterTest, PartialRowsAreRejectedAndAbortLeavesNothing) {
  TempDir dir("npy-stream");
  const std::string path = dir.File("aborted.npy");
  {
    NpyStreamWriter writer;
    ASSERT_OK(writer.Open(path, {24, 3}));
    EXPECT_THAT(writer.Append(std::vector<float>(71)),
                StatusIs(absl::StatusCode::kInvalidArgument));
    ASSERT_OK(writer.Append(std::vector<float>(72)));
    writer.Abort();
  }
  EXPECT_EQ(StrayFiles(dir), 0);
  {
    NpyStreamWriter destroyed_unclosed;
    ASSERT_OK(destroyed_unclosed.Open(path, {3}));
  }
  EXPECT_EQ(StrayFiles(dir), 0);
}

TEST(NpyStreamWriterTest, AMissingFolderIsNotFound) {
  TempDir dir("npy-stream");
  NpyStreamWriter writer;
  EXPECT_THAT(writer.Open(dir.File("no/such/folder/x.npy"), {3}),
              StatusIs(absl::StatusCode::kNotFound));
}

}  // namespace
}  // namespace bailando
