#include "hcm/interface/types.hpp"

#include <gtest/gtest.h>

#include "hcm/interface/subsystem_ids.hpp"

namespace hcm::interface {
namespace {

TEST(Types, AreaCategoryNamesRoundTrip) {
  for (auto c :
       {AreaCategory::kSafe, AreaCategory::kCaution, AreaCategory::kWarning, AreaCategory::kDanger}) {
    EXPECT_EQ(AreaCategoryFromString(ToString(c)), c);
  }
  EXPECT_EQ(ToString(AreaCategory::kWarning), "warning");
  EXPECT_FALSE(AreaCategoryFromString("Danger").has_value());  // names are case-sensitive
}

TEST(Types, AreaCategoriesAreOrderedByRisk) {
  EXPECT_LT(AreaCategory::kSafe, AreaCategory::kCaution);
  EXPECT_LT(AreaCategory::kCaution, AreaCategory::kWarning);
  EXPECT_LT(AreaCategory::kWarning, AreaCategory::kDanger);
  EXPECT_EQ(kAreaCategoryCount, 4);
}

TEST(Types, ResponseAndSetResultNames) {
  EXPECT_EQ(ToString(WorkCommandResponse::kFatalError), "fatalError");
  EXPECT_EQ(WorkCommandResponseFromString("busy"), WorkCommandResponse::kBusy);
  EXPECT_EQ(WorkCommandResponseFromString("received"), WorkCommandResponse::kReceived);
  EXPECT_FALSE(WorkCommandResponseFromString("fatal").has_value());
  EXPECT_EQ(ToString(SetResult::kSucceeded), "succeeded");
  EXPECT_EQ(SetResultFromString("failed"), SetResult::kFailed);
  EXPECT_FALSE(SetResultFromString("ok").has_value());
}

TEST(Types, FrameKindsTagDerivedTypes) {
  static_assert(WorldPose::kKind == FrameKind::kWorld);
  static_assert(SensorPose::kKind == FrameKind::kSensor);
  static_assert(WorkpiecePose::kKind == FrameKind::kWorkpiece);
  static_assert(!std::is_same_v<WorldPose, SensorPose>, "a sensor pose is not a world pose");
  EXPECT_EQ(ToString(FrameKind::kSensor), "sensor");
}

TEST(Types, ValueSemantics) {
  WorkCommand a;
  a.command_id = 3;
  a.properties.push_back({"grasp", "jaw"});
  WorkCommand b = a;
  EXPECT_EQ(a, b);
  b.properties[0].value = "vacuum";
  EXPECT_NE(a, b);
  HumanObstacleInfo item = PresenceInfo{{}, true};
  EXPECT_TRUE(std::holds_alternative<PresenceInfo>(item));
}

TEST(SubsystemIds, NamesAreDefinedAndDistinct) {
  EXPECT_EQ(SubsystemName(subsystem::kManipulationFunction), "manipulation-function");
  EXPECT_EQ(SubsystemName(subsystem::kWorkDetection), "work-detection");
  EXPECT_EQ(SubsystemName(subsystem::kSurroundingRecognition), "surrounding-recognition");
  EXPECT_FALSE(SubsystemName(0).has_value());
  EXPECT_FALSE(SubsystemName(999).has_value());
}

}  // namespace
}  // namespace hcm::interface
