// ReadFile / AtomicFileWriter: the same status code for the same failure everywhere, size limits,
// and no partial file at the target path, ever.
#include "core/common/file_io.h"

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>

#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"

namespace bailando {
namespace {

using ::bailando::testing::PathExists;
using ::bailando::testing::StatusIs;
using ::bailando::testing::TempDir;
using ::testing::HasSubstr;

int FilesIn(const std::string& dir) {
  int n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++n;
  return n;
}

TEST(FileIoTest, ReadFileReturnsTheBytes) {
  TempDir dir("file-io");
  const std::string bytes("a\0b\nc", 5);
  ASSERT_OK(WriteFileAtomically(dir.File("x.bin"), bytes));
  ASSERT_OK_AND_ASSIGN(const std::string read, ReadFile(dir.File("x.bin")));
  EXPECT_EQ(read, bytes);
  ASSERT_OK(WriteFileAtomically(dir.File("e"), ""));
  ASSERT_OK_AND_ASSIGN(const std::string empty_file, ReadFile(dir.File("e")));
  EXPECT_TRUE(empty_file.empty());
}

TEST(FileIoTest, FailuresHaveOneCodeEachAndNameThePath) {
  TempDir dir("file-io");
  EXPECT_THAT(ReadFile(dir.File("missing.json")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr(dir.File("missing.json"))));
  EXPECT_THAT(ReadFile(dir.path()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("folder")));
  EXPECT_THAT(WriteFileAtomically(dir.File("no/such/folder/x"), "x"),
              StatusIs(absl::StatusCode::kNotFound));
  ASSERT_OK(WriteFileAtomically(dir.File("big"), std::string(100, 'x')));
  EXPECT_THAT(ReadFile(dir.File("big"), 99),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("limit of 99")));
  EXPECT_OK(ReadFile(dir.File("big"), 100));
  if (::geteuid() != 0) {  // root reads anything
    ASSERT_EQ(::chmod(dir.File("big").c_str(), 0), 0);
    EXPECT_THAT(ReadFile(dir.File("big")), StatusIs(absl::StatusCode::kPermissionDenied));
  }
}

TEST(FileIoTest, TheTargetAppearsOnlyOnCommitAndReplacesTheOldFile) {
  TempDir dir("file-io");
  const std::string path = dir.File("out.txt");
  ASSERT_OK(WriteFileAtomically(path, "old"));
  {
    ASSERT_OK_AND_ASSIGN(AtomicFileWriter writer, AtomicFileWriter::Open(path));
    ASSERT_OK(writer.Write("new contents"));
    ASSERT_OK(writer.WriteAt(0, "NEW"));
    EXPECT_EQ(writer.bytes_written(), 12);
    EXPECT_EQ(ReadFile(path).value_or(""), "old") << "readers see the old file meanwhile";
    ASSERT_OK(writer.Commit());
  }
  EXPECT_EQ(ReadFile(path).value_or(""), "NEW contents");
  EXPECT_EQ(FilesIn(dir.path()), 1) << "no temporary left";
}

TEST(FileIoTest, AnAbandonedWriterLeavesNothing) {
  TempDir dir("file-io");
  {
    ASSERT_OK_AND_ASSIGN(AtomicFileWriter writer, AtomicFileWriter::Open(dir.File("partial")));
    ASSERT_OK(writer.Write("half a file"));
    AtomicFileWriter moved = std::move(writer);  // ownership moves with the writer
    EXPECT_THAT(writer.Commit(), StatusIs(absl::StatusCode::kFailedPrecondition));
  }
  EXPECT_FALSE(PathExists(dir.File("partial")));
  EXPECT_EQ(FilesIn(dir.path()), 0);
}

TEST(FileIoTest, RewritesPastTheEndAreRefused) {
  TempDir dir("file-io");
  ASSERT_OK_AND_ASSIGN(AtomicFileWriter writer, AtomicFileWriter::Open(dir.File("x")));
  ASSERT_OK(writer.Write("abc"));
  EXPECT_THAT(writer.WriteAt(2, "zz"), StatusIs(absl::StatusCode::kOutOfRange));
}

}  // namespace
}  // namespace bailando
