// .npy reader/writer: round trips, files numpy wrote (tests/data), float rows, malformed input.
#include "core/common/npy.h"

#include <cstring>
#include <limits>
#include <string>

#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"
#include "tests/support/temp_dir.h"
#include "tests/support/test_data.h"

namespace bailando {
namespace {

TEST(NpyTest, RoundTripsEveryWrittenType) {
  std::vector<float> f = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f, 8.0f};
  auto a = ParseNpy(SerializeNpy(MakeNpy(absl::MakeConstSpan(f), {2, 3})));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->dtype, NpyDtype::kFloat32);
  EXPECT_EQ(a->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a->ToFloat(), f);

  std::vector<int64_t> i = {423, 12, -1};
  auto b = ParseNpy(SerializeNpy(MakeNpy(absl::MakeConstSpan(i), {3})));
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(b->ShapeString(), "(3,)");
  EXPECT_EQ(*b->ToInt64(), i);

  std::vector<double> d = {};
  auto c = ParseNpy(SerializeNpy(MakeNpy(absl::MakeConstSpan(d), {0, 438})));
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->num_elements(), 0);
}

TEST(NpyTest, DataIsAlignedTo64Bytes) {
  std::vector<float> f(10, 1.0f);
  std::vector<uint8_t> bytes = SerializeNpy(MakeNpy(absl::MakeConstSpan(f), {10}));
  EXPECT_EQ((bytes.size() - f.size() * 4) % 64, 0u);
}

TEST(NpyTest, ReadsFilesWrittenByNumpy) {
  ASSERT_OK_AND_ASSIGN(const NpyArray music, testing::ReadTestNpy("bailando-tiny/music.npy"));
  EXPECT_EQ(music.shape, (std::vector<int64_t>{64, 438}));
  EXPECT_EQ(music.dtype, NpyDtype::kFloat32);
  ASSERT_OK_AND_ASSIGN(const NpyArray codes, testing::ReadTestNpy("bailando-tiny/first_codes.npy"));
  EXPECT_EQ(codes.dtype, NpyDtype::kInt64);
  EXPECT_EQ(codes.num_elements(), 2);
}

TEST(NpyTest, MissingFilesAreNotFoundAndNameThePath) {
  EXPECT_THAT(
      ReadNpy("/nonexistent/x.npy"),
      testing::StatusIs(absl::StatusCode::kNotFound, ::testing::HasSubstr("/nonexistent/x.npy")));
}

TEST(NpyTest, FloatRowsCheckShapeDtypeAndFiniteValues) {
  testing::TempDir dir("npy");
  const std::vector<float> joints(2 * 24 * 3, 0.5f);
  ASSERT_OK(WriteNpy(dir.File("joints.npy"), MakeNpy(absl::MakeConstSpan(joints), {2, 24, 3})));
  ASSERT_OK(WriteNpy(dir.File("flat.npy"), MakeNpy(absl::MakeConstSpan(joints), {2, 72})));
  ASSERT_OK_AND_ASSIGN(const FloatRows rows, ReadFloatRows(dir.File("joints.npy"), {24, 3}, 1));
  EXPECT_EQ(rows.rows, 2);
  EXPECT_EQ(rows.values, joints);
  ASSERT_OK_AND_ASSIGN(const FloatRows flat, ReadFloatRows(dir.File("flat.npy"), {24, 3}, 1));
  EXPECT_EQ(flat.values, joints);
  EXPECT_THAT(ReadFloatRows(dir.File("joints.npy"), {438}, 1),
              testing::StatusIs(absl::StatusCode::kInvalidArgument,
                                ::testing::HasSubstr("expected (N, 438)")));
  EXPECT_THAT(
      ReadFloatRows(dir.File("joints.npy"), {24, 3}, 3),
      testing::StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("at least 3")));
  std::vector<float> bad = joints;
  bad[80] = std::numeric_limits<float>::quiet_NaN();
  ASSERT_OK(WriteNpy(dir.File("nan.npy"), MakeNpy(absl::MakeConstSpan(bad), {2, 24, 3})));
  EXPECT_THAT(ReadFloatRows(dir.File("nan.npy"), {24, 3}, 1),
              testing::StatusIs(absl::StatusCode::kInvalidArgument,
                                ::testing::HasSubstr("row 1, column 8 is not finite")));
  const std::vector<int64_t> ints = {1, 2};
  ASSERT_OK(WriteNpy(dir.File("ints.npy"), MakeNpy(absl::MakeConstSpan(ints), {2, 1})));
  EXPECT_THAT(
      ReadFloatRows(dir.File("ints.npy"), {1}, 1),
      testing::StatusIs(absl::StatusCode::kInvalidArgument, ::testing::HasSubstr("dtype int64")));
}

TEST(NpyTest, FortranOrderIsTransposedToC) {
  // 2x3 array [[0,1,2],[3,4,5]] stored column-major: 0 3 1 4 2 5.
  std::string header = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }";
  header.append(64 - (10 + header.size() + 1) % 64, ' ');
  header.push_back('\n');
  std::vector<uint8_t> bytes = {0x93,
                                'N',
                                'U',
                                'M',
                                'P',
                                'Y',
                                1,
                                0,
                                static_cast<uint8_t>(header.size() & 0xff),
                                static_cast<uint8_t>(header.size() >> 8)};
  bytes.insert(bytes.end(), header.begin(), header.end());
  for (double v : {0.0, 3.0, 1.0, 4.0, 2.0, 5.0}) {
    uint8_t b[8];
    std::memcpy(b, &v, 8);
    bytes.insert(bytes.end(), b, b + 8);
  }
  auto a = ParseNpy(bytes);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->ToDouble(), (std::vector<double>{0, 1, 2, 3, 4, 5}));
}

TEST(NpyTest, RejectsMalformedInputWithMessages) {
  std::vector<float> f(6, 1.0f);
  std::vector<uint8_t> good = SerializeNpy(MakeNpy(absl::MakeConstSpan(f), {2, 3}));

  std::vector<uint8_t> truncated(good.begin(), good.end() - 5);
  auto t = ParseNpy(truncated);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("truncated"), std::string::npos) << t.status();

  std::vector<uint8_t> bad_magic = good;
  bad_magic[1] = 'X';
  EXPECT_FALSE(ParseNpy(bad_magic).ok());

  std::string s(good.begin(), good.end());
  std::string big_endian = s;
  big_endian.replace(big_endian.find("<f4"), 3, ">f4");
  auto be = ParseNpy(std::vector<uint8_t>(big_endian.begin(), big_endian.end()));
  ASSERT_FALSE(be.ok());
  EXPECT_NE(be.status().message().find("big-endian"), std::string::npos);

  std::string complex = s;
  complex.replace(complex.find("<f4"), 3, "<c8");
  EXPECT_FALSE(ParseNpy(std::vector<uint8_t>(complex.begin(), complex.end())).ok());

  std::string huge = s;
  huge.replace(huge.find("(2, 3)"), 6, "(9999999999999, 999999999)");
  EXPECT_FALSE(ParseNpy(std::vector<uint8_t>(huge.begin(), huge.end())).ok());

  // Every prefix of a valid file is rejected without crashing.
  for (size_t n = 0; n < good.size(); ++n) {
    EXPECT_FALSE(ParseNpy(absl::MakeConstSpan(good.data(), n)).ok()) << "prefix " << n;
  }
}

TEST(NpyTest, ToInt64RejectsNonIntegers) {
  std::vector<float> f = {1.0f, 2.5f};
  NpyArray a = MakeNpy(absl::MakeConstSpan(f), {2});
  EXPECT_FALSE(a.ToInt64().ok());
}

}  // namespace
}  // namespace bailando
