// JsonObjectReader: typed fields, key paths in messages, unknown keys refused.
#include "core/common/json_reader.h"

#include "gtest/gtest.h"
#include "tests/support/status_matchers.h"

namespace bailando {
namespace {

using ::bailando::testing::StatusIs;
using ::testing::HasSubstr;

TEST(JsonReaderTest, ReadsEveryTypeAndLeavesOptionalDefaults) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json root,
                       ParseJson(R"({"n": 3, "f": 2.0, "x": 0.5, "b": true, "s": "hi",
                                     "l": [1, 2], "d": [0.5], "names": ["a"], "o": {"k": 7},
                                     "nothing": null})",
                                 "test.json"));
  ASSERT_OK_AND_ASSIGN(JsonObjectReader r, JsonObjectReader::Of(root, "test.json"));
  int64_t n = 0, f = 0, absent = 9;
  double x = 0;
  bool b = false;
  std::string s;
  std::vector<int> l;
  std::vector<double> d;
  std::vector<std::string> names;
  EXPECT_OK(r.Read("n", &n));
  EXPECT_OK(r.Read("f", &f));  // integral floats are integers
  EXPECT_OK(r.Read("x", &x));
  EXPECT_OK(r.Read("b", &b));
  EXPECT_OK(r.Read("s", &s));
  EXPECT_OK(r.Read("l", &l));
  EXPECT_OK(r.Read("d", &d));
  EXPECT_OK(r.Read("names", &names));
  EXPECT_OK(r.ReadOptional("nothing", &absent));
  EXPECT_OK(r.ReadOptional("missing", &absent));
  ASSERT_OK_AND_ASSIGN(JsonObjectReader o, r.Object("o"));
  int k = 0;
  EXPECT_OK(o.Read("k", &k));
  EXPECT_OK(o.Finish());
  EXPECT_OK(r.Finish());
  EXPECT_EQ(n, 3);
  EXPECT_EQ(f, 2);
  EXPECT_EQ(absent, 9);
  EXPECT_EQ(k, 7);
  EXPECT_EQ(l, (std::vector<int>{1, 2}));
  EXPECT_EQ(names, std::vector<std::string>{"a"});
}

TEST(JsonReaderTest, ErrorsNameTheFileAndTheKeyPath) {
  EXPECT_THAT(
      ParseJson(R"({"lr": 1e999})", "config.json"),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("config.json: not valid JSON")));
  ASSERT_OK_AND_ASSIGN(
      const nlohmann::json root,
      ParseJson(R"({"gpt": {"n_head": "twelve", "list": [1, 2.5]}})", "config.json"));
  ASSERT_OK_AND_ASSIGN(JsonObjectReader top, JsonObjectReader::Of(root, "config.json"));
  ASSERT_OK_AND_ASSIGN(JsonObjectReader gpt, top.Object("gpt"));
  int heads = 0;
  EXPECT_THAT(gpt.Read("n_head", &heads),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("config.json: 'gpt.n_head' must be an integer")));
  std::vector<int> list;
  EXPECT_THAT(gpt.Read("list", &list), StatusIs(absl::StatusCode::kInvalidArgument,
                                                HasSubstr("'gpt.list[1]' must be an integer")));
  EXPECT_THAT(gpt.Read("missing", &heads),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'gpt.missing' is missing")));
  EXPECT_THAT(top.Object("nope"), StatusIs(absl::StatusCode::kInvalidArgument));
  int32_t small = 0;
  ASSERT_OK_AND_ASSIGN(const nlohmann::json big, ParseJson(R"({"v": 3000000000})", "x"));
  ASSERT_OK_AND_ASSIGN(JsonObjectReader rb, JsonObjectReader::Of(big, "x"));
  EXPECT_THAT(rb.Read("v", &small),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("out of range")));
}

TEST(JsonReaderTest, UnknownKeysAreRefusedUnlessIgnored) {
  ASSERT_OK_AND_ASSIGN(const nlohmann::json root, ParseJson(R"({"lr": 0.1, "lr_typo": 2})", "c"));
  {
    ASSERT_OK_AND_ASSIGN(JsonObjectReader r, JsonObjectReader::Of(root, "c"));
    double lr = 0;
    EXPECT_OK(r.Read("lr", &lr));
    EXPECT_THAT(r.Finish(), StatusIs(absl::StatusCode::kInvalidArgument,
                                     HasSubstr("'lr_typo' is not a known key")));
    r.Ignore("lr_typo");
    EXPECT_OK(r.Finish());
  }
  {
    ASSERT_OK_AND_ASSIGN(JsonObjectReader r, JsonObjectReader::Of(root, "c"));
    r.IgnoreOtherKeys();
    EXPECT_OK(r.Finish());
  }
}

TEST(JsonReaderTest, InvalidTextAndNonObjects) {
  EXPECT_THAT(ParseJson("{not json", "a.json"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("a.json: not valid JSON")));
  ASSERT_OK_AND_ASSIGN(const nlohmann::json list, ParseJson("[1, 2]", "a.json"));
  EXPECT_THAT(JsonObjectReader::Of(list, "a.json"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("must be an object")));
  EXPECT_THAT(ReadJsonFile("/nonexistent/a.json"), StatusIs(absl::StatusCode::kNotFound));
}

}  // namespace
}  // namespace bailando
