// Proto ↔ interface conversions: every type survives the round trip, and each shape problem is named.
#include "convert.hpp"

#include <gtest/gtest.h>

#include "hcm/interface/json.hpp"
#include "test_util.hpp"

namespace hi = hcm::interface;

namespace hcm::transport::convert {
namespace {

using hcm::transport::testing::Box;
using hcm::transport::testing::Command;
using hcm::transport::testing::Detections;

// The report's lines without the final newline.
std::string Lines(const hi::ValidationReport& report) {
  std::string text = report.ToString();
  if (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

template <class T, class P>
void ExpectRoundTrip(const T& value) {
  P proto;
  ToProto(value, &proto);
  // Also through the wire bytes, as a remote peer would receive it.
  P received;
  ASSERT_TRUE(received.ParseFromString(proto.SerializeAsString()));
  T back;
  hi::ValidationReport report;
  FromProto(received, &back, report);
  EXPECT_TRUE(report.ok()) << report.ToString();
  if constexpr (std::is_same_v<T, hi::CommandReception>) {  // no operator== on this one
    EXPECT_EQ(back.response, value.response);
    EXPECT_EQ(back.message, value.message);
  } else {
    EXPECT_EQ(back, value) << hi::ToJson(value);
  }
}

TEST(TransportConvert, RoundTripsEveryType) {
  ExpectRoundTrip<hi::WorldPosition, pb::Position>({std::nullopt, {1.0 / 3.0, -1e-300, 12345.678901234567}});
  ExpectRoundTrip<hi::SensorPosition, pb::Position>({10, {0.1, 0.2, 0.3}});
  ExpectRoundTrip<hi::WorldPose, pb::Pose>(
      {std::nullopt, {0.1, 0.2, 0.3}, {0, 0, 0.38268343236508978, 0.9238795325112867}});
  ExpectRoundTrip<hi::SensorPose, pb::Pose>({10, {0.1, 0.2, 0.3}, {1, 0, 0, 0}});
  ExpectRoundTrip<hi::WorkpiecePose, pb::Pose>({0, {0, 0, 0.02}, {0, 1, 0, 0}});
  ExpectRoundTrip<hi::Area3D, pb::Area3D>(Box());
  ExpectRoundTrip<hi::Property, pb::Property>({"speed", "0.5"});

  hi::WorkCommand full = Command(18446744073709551615ull);  // the largest ID survives
  full.discharge_candidate_area = hi::Area3D{{std::nullopt, {0, 0.4, 0}}, {std::nullopt, {0.2, 0.6, 0.1}}};
  full.properties = {{"grasp", "vacuum"}, {"speed", "0.25"}};
  ExpectRoundTrip<hi::WorkCommand, pb::WorkCommand>(full);
  hi::WorkCommand minimal = Command(0);
  minimal.discharge_pose.reset();
  ExpectRoundTrip<hi::WorkCommand, pb::WorkCommand>(minimal);

  ExpectRoundTrip<hi::ErrorInfo, pb::ErrorInfo>({hi::subsystem::kWorkDetection, "no workpiece found"});
  ExpectRoundTrip<hi::WorkResult, pb::WorkResult>({7, true, 4.25, {}});
  ExpectRoundTrip<hi::WorkResult, pb::WorkResult>(
      {8, false, 0.5, {{hi::subsystem::kArm, "emergency stop"}, {hi::subsystem::kEndEffector, "grip lost"}}});
  ExpectRoundTrip<hi::WorkpieceRecognitionResultList, pb::WorkpieceRecognitionResultList>(Detections());
  ExpectRoundTrip<hi::WorkpieceRecognitionResultList, pb::WorkpieceRecognitionResultList>({});
  ExpectRoundTrip<hi::DischargePositionResult, pb::DischargePositionResult>(
      {hi::SensorPose{3, {0.1, 0.2, 0}, {0, 0, 0, 1}}, 0.75});
  ExpectRoundTrip<hi::DischargePositionResult, pb::DischargePositionResult>(
      {hi::SensorPose{std::nullopt, {0.1, 0.2, 0}, {0, 0, 0, 1}}, std::nullopt});
  hi::AreaSettingList areas;
  for (hi::AreaCategory c : {hi::AreaCategory::kSafe, hi::AreaCategory::kCaution, hi::AreaCategory::kWarning,
                             hi::AreaCategory::kDanger}) {
    areas.settings.push_back({Box(), c});
  }
  ExpectRoundTrip<hi::AreaSettingList, pb::AreaSettingList>(areas);
  ExpectRoundTrip<hi::AreaSetting, pb::AreaSetting>(areas.settings[3]);
  hi::WsRecognitionResult ws;
  ws.items.push_back(hi::PointInfo{{4, {0.1, 0.2, 0.3}}});
  ws.items.push_back(hi::PresenceInfo{Box(), true});
  ws.items.push_back(hi::PresenceInfo{Box(), false});
  ExpectRoundTrip<hi::WsRecognitionResult, pb::WsRecognitionResult>(ws);
  ExpectRoundTrip<hi::WsRecognitionResult, pb::WsRecognitionResult>({});
  hi::SurroundingRecognitionResult s{
      {{hi::AreaCategory::kDanger, true}, {hi::AreaCategory::kWarning, false}}};
  ExpectRoundTrip<hi::SurroundingRecognitionResult, pb::SurroundingRecognitionResult>(s);
  ExpectRoundTrip<hi::IntrusionInfo, pb::IntrusionInfo>({hi::AreaCategory::kCaution, true});
  for (auto r : {hi::WorkCommandResponse::kReceived, hi::WorkCommandResponse::kBusy,
                 hi::WorkCommandResponse::kFatalError}) {
    ExpectRoundTrip<hi::CommandReception, pb::WorkCommandReception>(
        {r, r == hi::WorkCommandResponse::kBusy ? "busy: command 7 is running" : ""});
  }
  for (auto r : {hi::SetResult::kSucceeded, hi::SetResult::kFailed}) {
    hi::SetResult back = hi::SetResult::kFailed;
    hi::ValidationReport report;
    FromProto(ToProto(r), &back, report, "/result");
    EXPECT_TRUE(report.ok());
    EXPECT_EQ(back, r);
  }
}

TEST(TransportConvert, AbsentFrameIdStaysAbsentAndZeroStaysZero) {
  pb::Position p;
  ToProto(hi::WorldPosition{std::nullopt, {1, 2, 3}}, &p);
  EXPECT_FALSE(p.has_frame_id());
  ToProto(hi::WorldPosition{0, {1, 2, 3}}, &p);
  EXPECT_TRUE(p.has_frame_id());
}

TEST(TransportConvert, MissingMandatoryFieldsAreNamed) {
  pb::WorkCommand command;
  command.set_command_id(3);
  command.set_workpiece_type_id(2);
  hi::WorkCommand out;
  hi::ValidationReport report;
  FromProto(command, &out, report);
  EXPECT_EQ(Lines(report), "/workArea: missing mandatory field 'workArea'");

  command.mutable_work_area()->mutable_start()->add_position(0);
  report = {};
  FromProto(command, &out, report);
  EXPECT_EQ(Lines(report), "/workArea/end: missing mandatory field 'end'");

  pb::WorkpieceRecognitionResultList list;
  list.add_workpieces()->set_workpiece_type_id(2);
  hi::WorkpieceRecognitionResultList detections;
  report = {};
  FromProto(list, &detections, report);
  EXPECT_EQ(Lines(report), "/workpieces/0/pose: missing mandatory field 'pose'");
}

// Spec §2.4.1: commandId, workpieceTypeId, subsystemId, success, cycleTime, present, intruded are
// mandatory. On the wire an unset number must not read as 0 (command 0, type 0) or an unset flag as false.
TEST(TransportConvert, MandatoryNumberMissingOnTheWireIsNamedNotReadAsZero) {
  pb::WorkCommand command;
  ToProto(Box(), command.mutable_work_area());
  hi::WorkCommand out;
  hi::ValidationReport report;
  FromProto(command, &out, report);
  EXPECT_EQ(Lines(report),
            "/commandId: missing mandatory field 'commandId'\n/workpieceTypeId: missing mandatory field "
            "'workpieceTypeId'");
  command.set_command_id(0);  // set to 0: present
  command.set_workpiece_type_id(0);
  report = {};
  FromProto(command, &out, report);
  EXPECT_TRUE(report.ok()) << Lines(report);

  pb::WorkResult result;
  result.add_errors()->set_message("x");
  hi::WorkResult result_out;
  report = {};
  FromProto(result, &result_out, report);
  EXPECT_EQ(Lines(report),
            "/commandId: missing mandatory field 'commandId'\n/success: missing mandatory field "
            "'success'\n/cycleTime: missing mandatory field 'cycleTime'\n/errors/0/subsystemId: missing "
            "mandatory field 'subsystemId'");

  pb::SurroundingRecognitionResult s;
  s.add_intrusions()->set_category(pb::AREA_CATEGORY_DANGER);
  hi::SurroundingRecognitionResult s_out;
  report = {};
  FromProto(s, &s_out, report);
  EXPECT_EQ(Lines(report), "/intrusions/0/intruded: missing mandatory field 'intruded'");

  pb::WsRecognitionResult ws;
  ToProto(Box(), ws.add_items()->mutable_presence()->mutable_area());
  hi::WsRecognitionResult ws_out;
  report = {};
  FromProto(ws, &ws_out, report);
  EXPECT_EQ(Lines(report), "/items/0/present: missing mandatory field 'present'");
}

TEST(TransportConvert, UnspecifiedEnumsAndEmptyOneofsAreNamed) {
  pb::AreaSettingList areas;
  pb::AreaSetting* setting = areas.add_settings();
  ToProto(Box(), setting->mutable_area());
  hi::AreaSettingList out;
  hi::ValidationReport report;
  FromProto(areas, &out, report);
  EXPECT_EQ(
      Lines(report),
      "/settings/0/category: unspecified or unknown AreaCategory 0 (expected one of AREA_CATEGORY_SAFE, "
      "AREA_CATEGORY_CAUTION, AREA_CATEGORY_WARNING, AREA_CATEGORY_DANGER)");

  pb::WsRecognitionResult ws;
  ws.add_items();
  hi::WsRecognitionResult ws_out;
  report = {};
  FromProto(ws, &ws_out, report);
  EXPECT_EQ(Lines(report), "/items/0: a HumanObstacleInfo must be a 'point' or a 'presence'; neither is set");

  pb::SurroundingRecognitionResult s;
  s.add_intrusions()->set_category(static_cast<pb::AreaCategory>(17));  // an unknown future value
  hi::SurroundingRecognitionResult s_out;
  report = {};
  FromProto(s, &s_out, report, "/result");
  EXPECT_EQ(report.problems.at(0).path, "/result/intrusions/0/category");
}

TEST(TransportConvert, PrefixedMovesEveryPath) {
  hi::ValidationReport report;
  report.Add("/start/position/1", "NaN is not a coordinate");
  report.Add("", "whole");
  const hi::ValidationReport moved = Prefixed(report, "/area");
  EXPECT_EQ(Lines(moved), "/area/start/position/1: NaN is not a coordinate\n/area: whole");
}

}  // namespace
}  // namespace hcm::transport::convert
