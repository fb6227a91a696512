#include "hcm/interface/validation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace hcm::interface {
namespace {

WorldPosition P(double x, double y, double z) { return {std::nullopt, {x, y, z}}; }

WorkCommand ValidCommand() {
  WorkCommand c;
  c.command_id = 7;
  c.workpiece_type_id = 2;
  c.work_area = {P(0.3, -0.2, 0.0), P(0.7, 0.2, 0.3)};
  c.discharge_pose = WorldPose{0, {0.1, 0.5, 0.1}, {0, 0, 0, 1}};
  c.properties = {{"grasp", "vacuum"}};
  return c;
}

// The report as "path: reason" lines, for exact comparisons.
std::vector<std::string> Lines(const ValidationReport& report) {
  std::vector<std::string> lines;
  for (const auto& p : report.problems) lines.push_back(p.ToString());
  return lines;
}

TEST(Validation, AcceptsTheSpecExampleCommand) {
  const ValidationReport report = Validate(ValidCommand());
  EXPECT_TRUE(report.ok()) << report.ToString();
  EXPECT_TRUE(report.problems.empty());
}

TEST(Validation, NanAndInfinityAreNamedByIndex) {
  WorkCommand c = ValidCommand();
  c.work_area.start.position[1] = std::nan("");
  c.discharge_pose->position[2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Lines(Validate(c)), (std::vector<std::string>{
                                    "/workArea/start/position/1: NaN is not a coordinate",
                                    "/dischargePose/position/2: infinite value is not a coordinate",
                                }));
}

TEST(Validation, ValueCountMustMatchTheRepresentation) {
  WorkCommand c = ValidCommand();
  c.work_area.end.position = {0.7, 0.2};
  c.discharge_pose->orientation = {0, 0, 1};
  EXPECT_EQ(Lines(Validate(c)),
            (std::vector<std::string>{
                "/workArea/end/position: expected 3 values for cartesian_m, got 2",
                "/dischargePose/orientation: expected 4 values for quaternion_xyzw, got 3",
            }));
}

TEST(Validation, NonUnitQuaternionIsRejectedButSmallRoundOffIsNot) {
  WorkCommand c = ValidCommand();
  c.discharge_pose->orientation = {0, 0, 0.7071, 0.7071};  // norm 0.99999, typed with 4 digits
  EXPECT_TRUE(Validate(c).ok());
  c.discharge_pose->orientation = {0, 0, 0, 2};
  EXPECT_EQ(
      Lines(Validate(c)),
      (std::vector<std::string>{
          "/dischargePose/orientation: not a unit quaternion [x, y, z, w]: norm 2 (allowed 1 ± 0.0001)"}));
}

TEST(Validation, DegenerateAreaIsAnErrorPerAxis) {
  Area3D area{P(0.3, 0.2, 0.1), P(0.7, 0.2, 0.1)};
  EXPECT_EQ(Lines(Validate(area)),
            (std::vector<std::string>{
                "/: degenerate area: start and end are equal on the y axis, so the box has no volume",
                "/: degenerate area: start and end are equal on the z axis, so the box has no volume",
            }));
}

TEST(Validation, InvertedAreaIsAWarningOrAnErrorWhenStrict) {
  Area3D area{P(0.7, 0.2, 0.0), P(0.3, -0.2, 0.3)};
  const ValidationReport lenient = Validate(area);
  EXPECT_TRUE(lenient.ok());
  EXPECT_EQ(Lines(lenient),
            (std::vector<std::string>{
                "warning: /: inverted area: end is below start on the x axis (accepted as the "
                "same box; the spec allows any diagonal)",
                "warning: /: inverted area: end is below start on the y axis (accepted as the "
                "same box; the spec allows any diagonal)",
            }));
  ValidationContext strict;
  strict.strict_area_order = true;
  const ValidationReport report = Validate(area, strict);
  EXPECT_FALSE(report.ok());
  EXPECT_EQ(report.error_count(), 2);
  EXPECT_EQ(report.problems[0].ToString(), "/: inverted area: end is below start on the x axis");
}

TEST(Validation, AreaComparesInMetresAcrossRepresentations) {
  FrameRegistry frames = FrameRegistry::Default();
  frames.Add({1, "world_mm", FrameKind::kWorld, 0, Eigen::Isometry3d::Identity(),
              PositionRepresentation::kCartesianMillimetres});
  ValidationContext context;
  context.frames = &frames;
  Area3D area{{1, {300, -200, 0}}, {1, {700, 200, 300}}};
  EXPECT_TRUE(Validate(area, context).ok());
  Area3D mixed{{0, {0.3, -0.2, 0.0}}, {1, {700, 200, 300}}};
  EXPECT_EQ(
      Lines(Validate(mixed, context)),
      (std::vector<std::string>{"/: start (FrameId 0) and end (FrameId 1) must use one FrameId: the box is "
                                "axis-aligned in that frame"}));
}

TEST(Validation, UnknownFrameIdListsTheRegisteredOnes) {
  WorkCommand c = ValidCommand();
  c.discharge_pose->frame_id = 12;
  EXPECT_EQ(Lines(Validate(c)),
            (std::vector<std::string>{"/dischargePose/frameId: unknown FrameId 12 (registered: 0)"}));
}

TEST(Validation, WorldDataMustBeInAWorldFrame) {
  FrameRegistry frames = FrameRegistry::Default();
  frames.Add({10, "bin_camera", FrameKind::kSensor, 0, Eigen::Isometry3d::Identity()});
  ValidationContext context;
  context.frames = &frames;
  WorkCommand c = ValidCommand();
  c.discharge_pose->frame_id = 10;
  EXPECT_EQ(
      Lines(Validate(c, context)),
      (std::vector<std::string>{"/dischargePose/frameId: FrameId 10 ('bin_camera') is a sensor frame, but "
                                "a world frame is required here"}));
  // A sensor pose in the sensor frame is fine.
  SensorPose pose{10, {0, 0, 1}, {0, 0, 0, 1}};
  EXPECT_TRUE(Validate(pose, context).ok());
}

TEST(Validation, OmittedFrameIdWithoutAgreedDefaultIsMissing) {
  const FrameRegistry frames = FrameRegistry::FromYamlString(
      "frames: [{id: 0, kind: world}, {id: 10, kind: sensor, parent: 0}]\ndefaults: {world: 0}");
  ValidationContext context;
  context.frames = &frames;
  SensorPose pose{std::nullopt, {0, 0, 1}, {0, 0, 0, 1}};
  EXPECT_EQ(
      Lines(Validate(pose, context)),
      (std::vector<std::string>{"/frameId: missing: there is no agreed default sensor frame, so the FrameId "
                                "must be given"}));
}

TEST(Validation, UnknownWorkpieceTypeWhenARegistryIsGiven) {
  const std::set<WorkpieceTypeId> known = {1, 3};
  ValidationContext context;
  context.known_workpiece_types = &known;
  EXPECT_EQ(Lines(Validate(ValidCommand(), context)),
            (std::vector<std::string>{"/workpieceTypeId: unknown workpiece type 2 (known: 1, 3)"}));
}

TEST(Validation, PropertiesNeedUniqueNonEmptyNames) {
  WorkCommand c = ValidCommand();
  c.properties = {{"grasp", "vacuum"}, {"", "x"}, {"grasp", "jaw"}};
  EXPECT_EQ(Lines(Validate(c)), (std::vector<std::string>{
                                    "/properties/1/name: a property needs a name",
                                    "/properties/2/name: duplicate property 'grasp' (first at /properties/0)",
                                }));
}

TEST(Validation, WorkResultRules) {
  WorkResult r{7, false, -1.0, {{2, ""}}};
  EXPECT_EQ(Lines(Validate(r)), (std::vector<std::string>{
                                    "/cycleTime: must be a finite, non-negative time in seconds",
                                    "/errors/0/message: must say what went wrong (empty message)",
                                }));
  WorkResult silent_failure{7, false, 1.0, {}};
  const ValidationReport report = Validate(silent_failure);
  EXPECT_TRUE(report.ok());
  EXPECT_EQ(
      Lines(report),
      (std::vector<std::string>{"warning: /errors: a failed work result should say why (no ErrorInfo)"}));
}

TEST(Validation, SurroundingResultMustShowLiveness) {
  EXPECT_EQ(Lines(Validate(SurroundingRecognitionResult{})),
            (std::vector<std::string>{"/intrusions: must carry at least one IntrusionInfo: that is how the "
                                      "surrounding subsystem shows it is alive"}));
  SurroundingRecognitionResult contradictory{
      {{AreaCategory::kDanger, true}, {AreaCategory::kSafe, false}, {AreaCategory::kDanger, false}}};
  EXPECT_EQ(
      Lines(Validate(contradictory)),
      (std::vector<std::string>{"/intrusions/2: contradicts /intrusions/0: category 'danger' is reported "
                                "both intruded and clear"}));
  EXPECT_TRUE(Validate(SurroundingRecognitionResult{{{AreaCategory::kCaution, false}}}).ok());
}

TEST(Validation, RecognitionResultsCheckEveryPose) {
  WorkpieceRecognitionResultList list;
  list.workpieces.push_back(
      {2, SensorPose{0, {0, 0, 1}, {0, 0, 0, 1}}, WorkpiecePose{0, {0, 0}, {0, 0, 0, 1}}, std::nan("")});
  EXPECT_EQ(Lines(Validate(list)),
            (std::vector<std::string>{
                "/workpieces/0/graspPose/position: expected 3 values for cartesian_m, got 2",
                "/workpieces/0/graspability: graspability must be a finite number",
            }));
}

TEST(Validation, WsItemsAndAreaSettingsAreChecked) {
  WsRecognitionResult ws;
  ws.items.push_back(PointInfo{{std::nullopt, {0, std::nan(""), 1}}});
  ws.items.push_back(PresenceInfo{{P(0, 0, 0), P(1, 0, 1)}, true});
  EXPECT_EQ(
      Lines(Validate(ws)),
      (std::vector<std::string>{
          "/items/0/position/position/1: NaN is not a coordinate",
          "/items/1/area: degenerate area: start and end are equal on the y axis, so the box has no volume",
      }));
  AreaSettingList settings{
      {{{P(0, 0, 0), P(1, 1, 1)}, AreaCategory::kDanger}, {{P(0, 0, 0), P(0, 1, 1)}, AreaCategory::kSafe}}};
  EXPECT_EQ(Lines(Validate(settings)),
            (std::vector<std::string>{
                "/settings/1/area: degenerate area: start and end are equal on the x axis, so "
                "the box has no volume"}));
}

TEST(Validation, ReportPrintsErrorsBeforeWarnings) {
  ValidationReport report;
  report.Add("/a", "first warning", Problem::Severity::kWarning);
  report.Add("/b", "an error");
  EXPECT_EQ(report.ToString(), "/b: an error\nwarning: /a: first warning\n");
  EXPECT_EQ(report.error_count(), 1);
}

}  // namespace
}  // namespace hcm::interface
