// HCM_THROW_UNLESS: throws in every build type with the message, the condition and where it failed.
#include "hcm/common/throw.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>

namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::ThrowsMessage;

int Checked(int n) {
  HCM_THROW_UNLESS(n >= 0, "n must not be negative, got " << n);
  return n;
}

TEST(ThrowUnless, PassesThroughWhenTheConditionHolds) { EXPECT_EQ(Checked(3), 3); }

TEST(ThrowUnless, ThrowsWithMessageConditionAndPlace) {
  EXPECT_THAT([] { Checked(-2); }, ThrowsMessage<std::invalid_argument>(AllOf(
                                       HasSubstr("n must not be negative, got -2"),
                                       HasSubstr("(failed: n >= 0, at "), HasSubstr("throw_test.cpp:"))));
}

TEST(ThrowUnless, EvaluatesTheMessageOnlyOnFailure) {
  int evaluations = 0;
  auto message = [&] {
    ++evaluations;
    return "unused";
  };
  HCM_THROW_UNLESS(true, message());
  EXPECT_EQ(evaluations, 0);
}

}  // namespace
