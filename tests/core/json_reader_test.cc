// The one strict JSON reader: syntax errors with line and column, duplicate keys, and
// bounded work on hostile input (issue 19, items 6 and 7).
#include <gtest/gtest.h>

#include <string>

#include "core/json_reader.h"

namespace {

using testbed::JsonError;
using testbed::ParseJsonText;

std::string ErrorOf(const std::string& text) {
  try {
    ParseJsonText(text, "f.json");
  } catch (const JsonError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonReader, SyntaxAndDuplicateKeysNameTheSpot) {
  EXPECT_EQ(ErrorOf(R"({"a": 1, "b": [1, 2]})"), "");
  EXPECT_NE(ErrorOf("{\"a\": 1,\n \"b\": [ }").find("f.json:2:"), std::string::npos);
  EXPECT_EQ(ErrorOf(R"({"a": {"k": 1, "k": 2}})"), "f.json: /a/k: duplicate key");
}

TEST(JsonReader, DeepNestingIsRefusedEarly) {
  // 64 levels parse; 65 do not, naming the path; 100000 fail at once (this used to take
  // gigabytes).
  auto nested = [](int depth) { return std::string(depth, '[') + std::string(depth, ']'); };
  EXPECT_EQ(ErrorOf(nested(64)), "");
  const std::string e = ErrorOf(nested(65));
  EXPECT_NE(e.find("nested deeper than 64 levels"), std::string::npos) << e;
  EXPECT_EQ(e.rfind("f.json: /0/0/", 0), 0u) << e;
  EXPECT_NE(ErrorOf(R"({"a": )" + nested(100000) + "}").find("f.json: /a/0/0"), std::string::npos);
}

TEST(JsonReader, NumbersBeyondADoubleNameThePath) {
  EXPECT_EQ(ErrorOf(R"({"t": [0, 1e400]})"), "f.json: /t/1: number out of the range of a double");
  EXPECT_EQ(ErrorOf(R"({"t": [0, 1e300]})"), "");
}

}  // namespace
