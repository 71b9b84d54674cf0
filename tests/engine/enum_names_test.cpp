// The name tables (engine/enum_names.h) and FieldCheck (engine/field_check.h): the words and
// messages every options struct and CLI flag shares.
#include "vkslam/engine/enum_names.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/core/robust_loss.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using testing::ExpectError;

TEST(EnumNamesTest, NamesParseAndListFromOneTable) {
  EXPECT_STREQ(EnumName(Backend::kVulkan), "vulkan");
  EXPECT_STREQ(EnumName(static_cast<Backend>(7)), "?");
  EXPECT_EQ(ParseEnum<Backend>("CPU"), Backend::kCpu);
  EXPECT_EQ(EnumNameList<Backend>(), (std::vector<std::string>{"cpu", "vulkan", "auto"}));
  for (const std::string& name : EnumNameList<RobustLoss>()) {
    EXPECT_EQ(EnumName(ParseEnum<RobustLoss>(name)), name);
  }
  ExpectError([] { ParseEnum<Backend>("cuda"); }, Error::Category::kInvalidArgument,
              "unknown backend 'cuda' (expected cpu, vulkan or auto)");
  ExpectError([] { ParseEnum<Backend>(""); }, Error::Category::kInvalidArgument,
              "unknown backend ''");
}

TEST(EnumNamesTest, JoinAlternatives) {
  EXPECT_EQ(internal::JoinAlternatives({}), "");
  EXPECT_EQ(internal::JoinAlternatives({"a"}), "a");
  EXPECT_EQ(internal::JoinAlternatives({"a", "b"}), "a or b");
  EXPECT_EQ(internal::JoinAlternatives({"a", "b", "c"}), "a, b or c");
}

TEST(FieldCheckTest, TheFirstBrokenRuleWinsAndNamesTheField) {
  EXPECT_EQ(FieldCheck("Options").Positive("a", 1.0).InRange("n", 3, 1, 5).problem(), "");
  EXPECT_EQ(FieldCheck("Options").Positive("a", -1.0).InRange("n", 9, 1, 5).problem(),
            "Options::a = -1 must be finite and > 0");
  EXPECT_EQ(FieldCheck("Options").Positive("a", 1.0).InRange("n", 9, 1, 5).problem(),
            "Options::n = 9 must be in [1, 5]");
  EXPECT_EQ(FieldCheck("O").NonNegative("x", std::nan("")).problem(),
            "O::x = nan must be finite and >= 0");
  EXPECT_EQ(FieldCheck("O").Positive("x", INFINITY).problem(), "O::x = inf must be finite and > 0");
  EXPECT_EQ(FieldCheck("O").InHalfOpenAbove("deg", 0.0, 0.0, 180.0).problem(),
            "O::deg = 0 must be in (0, 180]");
  EXPECT_EQ(FieldCheck("O").InHalfOpenBelow("f", 1.0, 0.0, 1.0).problem(),
            "O::f = 1 must be in [0, 1)");
  EXPECT_EQ(FieldCheck("O").InClosed("f", std::nan(""), 0.0, 1.0).problem(),
            "O::f = nan must be in [0, 1]");
  EXPECT_EQ(FieldCheck("O").Rule(false, "mode", std::string("x"), "is odd").problem(),
            "O::mode = x is odd");
  EXPECT_EQ(FieldCheck("O").InClosed("f", 0.25, 0.0, 1.0).problem(), "");
}

TEST(FieldCheckTest, ValuesPrintAsTheShortestTextThatReadsBack) {
  EXPECT_EQ(FormatFieldValue(0.08f), "0.08");
  EXPECT_EQ(FormatFieldValue(0.1), "0.1");
  EXPECT_EQ(FormatFieldValue(1e-4f), "0.0001");
  EXPECT_EQ(FormatFieldValue(1.0000001), "1.0000001");
  EXPECT_EQ(FormatFieldValue(-3.0), "-3");
  EXPECT_EQ(FormatFieldValue(-INFINITY), "-inf");
}

TEST(FieldCheckTest, NestedProblemsCarryTheMemberPath) {
  const std::string inner = FieldCheck("Inner").Positive("sigma", 0.0).problem();
  EXPECT_EQ(FieldCheck("Outer").Nested("photometric", inner).problem(),
            "Outer::photometric.sigma = 0 must be finite and > 0");
  EXPECT_EQ(FieldCheck("Outer").Nested("a", "").Positive("b", 0.02).problem(), "");
  ExpectError([&] { ThrowIfInvalid(inner); }, Error::Category::kInvalidArgument,
              "Inner::sigma = 0");
  ThrowIfInvalid("");  // no problem, no throw
}

}  // namespace
}  // namespace vkslam
