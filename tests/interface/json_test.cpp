#include "hcm/interface/json.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace hcm::interface {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(HCM_SOURCE_DIR) / "tests/data/interface";

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

template <class T>
void ExpectRoundTrip(const T& value) {
  const std::string text = ToJson(value);
  const Decoded<T> decoded = FromJson<T>(text);
  ASSERT_TRUE(decoded.ok()) << text << "\n" << decoded.report.ToString();
  EXPECT_EQ(*decoded.value, value) << text;
  EXPECT_EQ(ToJson(*decoded.value), text);
}

WorldPosition P(double x, double y, double z) { return {std::nullopt, {x, y, z}}; }
Area3D Box() { return {P(0.3, -0.2, 0.0), {0, {0.7, 0.2, 0.3}}}; }

TEST(Json, EncodesTheSpecExampleWithLowerCamelCaseNames) {
  WorkCommand c;
  c.command_id = 7;
  c.workpiece_type_id = 2;
  c.work_area = {{0, {0.3, -0.2, 0.0}}, {0, {0.7, 0.2, 0.3}}};
  c.discharge_pose = WorldPose{0, {0.1, 0.5, 0.1}, {0, 0, 0, 1}};
  c.properties = {{"grasp", "vacuum"}};
  EXPECT_EQ(
      ToJson(c),
      R"({"commandId":7,"dischargePose":{"frameId":0,"orientation":[0.0,0.0,0.0,1.0],"position":[0.1,0.5,0.1]},)"
      R"("properties":[{"name":"grasp","value":"vacuum"}],"workArea":{"end":{"frameId":0,"position":[0.7,0.2,0.3]},)"
      R"("start":{"frameId":0,"position":[0.3,-0.2,0.0]}},"workpieceTypeId":2})");
  const auto decoded = FromJson<WorkCommand>(ReadFile(kData / "good/work_command.json"));
  ASSERT_TRUE(decoded.ok()) << decoded.report.ToString();
  EXPECT_EQ(*decoded.value, c);
}

TEST(Json, RoundTripsEveryType) {
  ExpectRoundTrip(P(1.0 / 3.0, -1e-300, 12345.678901234567));
  ExpectRoundTrip(SensorPosition{10, {0.1, 0.2, 0.3}});
  ExpectRoundTrip(WorldPose{std::nullopt, {0.1, 0.2, 0.3}, {0, 0, 0.38268343236508978, 0.92387953251128674}});
  ExpectRoundTrip(SensorPose{10, {0.1, 0.2, 0.3}, {1, 0, 0, 0}});
  ExpectRoundTrip(WorkpiecePose{100, {0, 0, 0.02}, {0, 1, 0, 0}});
  ExpectRoundTrip(Box());
  ExpectRoundTrip(Property{"speed", "0.5"});
  WorkCommand full;
  full.command_id = 18446744073709551615ull;  // the largest ID survives the trip
  full.workpiece_type_id = 9;
  full.work_area = Box();
  full.discharge_candidate_area = Box();
  full.discharge_pose = WorldPose{0, {0.1, 0.5, 0.1}, {0, 0, 0, 1}};
  full.properties = {{"arm", "left"}, {"grasp", "jaw"}};
  ExpectRoundTrip(full);
  WorkCommand minimal;
  minimal.work_area = Box();
  ExpectRoundTrip(minimal);
  ExpectRoundTrip(ErrorInfo{5, "surrounding recognition silent for 0.2 s"});
  ExpectRoundTrip(WorkResult{7, true, 3.25, {}});
  ExpectRoundTrip(WorkResult{8, false, 0.5, {{2, "no graspable workpiece"}, {1, "unicode: 把持不可"}}});
  WorkpieceRecognitionResult r{2, SensorPose{10, {0, 0, 1}, {0, 0, 0, 1}},
                               WorkpiecePose{100, {0, 0, 0.01}, {1, 0, 0, 0}}, 0.75};
  ExpectRoundTrip(r);
  ExpectRoundTrip(WorkpieceRecognitionResultList{{r, {3, SensorPose{10, {0, 0, 1}, {0, 0, 0, 1}}, {}, {}}}});
  ExpectRoundTrip(WorkpieceRecognitionResultList{});
  ExpectRoundTrip(DischargePositionResult{SensorPose{11, {0, 0, 1}, {0, 0, 0, 1}}, 0.5});
  ExpectRoundTrip(DischargePositionResult{SensorPose{11, {0, 0, 1}, {0, 0, 0, 1}}, std::nullopt});
  ExpectRoundTrip(AreaSetting{Box(), AreaCategory::kWarning});
  ExpectRoundTrip(AreaSettingList{{{Box(), AreaCategory::kDanger}, {Box(), AreaCategory::kSafe}}});
  ExpectRoundTrip(PointInfo{{10, {0.1, 0.2, 1.5}}});
  ExpectRoundTrip(PresenceInfo{Box(), true});
  ExpectRoundTrip(WsRecognitionResult{{PointInfo{{10, {0.1, 0.2, 1.5}}}, PresenceInfo{Box(), false}}});
  ExpectRoundTrip(IntrusionInfo{AreaCategory::kCaution, true});
  ExpectRoundTrip(
      SurroundingRecognitionResult{{{AreaCategory::kCaution, true}, {AreaCategory::kDanger, false}}});
  for (auto c :
       {AreaCategory::kSafe, AreaCategory::kCaution, AreaCategory::kWarning, AreaCategory::kDanger}) {
    ExpectRoundTrip(c);
  }
  for (auto w :
       {WorkCommandResponse::kReceived, WorkCommandResponse::kBusy, WorkCommandResponse::kFatalError}) {
    ExpectRoundTrip(w);
  }
  ExpectRoundTrip(SetResult::kSucceeded);
  ExpectRoundTrip(SetResult::kFailed);
}

TEST(Json, StrictDecodingListsEveryProblemWithItsPointer) {
  const auto decoded = FromJson<WorkCommand>(
      R"({"commandId": "7", "workArea": {"start": {"position": [0, 0, 0], "frameId": 1.5}, "end": 3},)"
      R"( "properties": [{"name": "grasp"}], "colour": "red"})");
  EXPECT_FALSE(decoded.ok());
  std::vector<std::string> lines;
  for (const auto& p : decoded.report.problems) lines.push_back(p.ToString());
  EXPECT_EQ(lines, (std::vector<std::string>{
                       "/colour: unknown field 'colour' (allowed: commandId, workpieceTypeId, workArea, "
                       "dischargeCandidateArea, dischargePose, properties)",
                       "/workpieceTypeId: missing mandatory field 'workpieceTypeId'",
                       "/commandId: expected a non-negative integer, got a string",
                       "/workArea/start/frameId: must be an integer, got 1.5",
                       "/workArea/end: expected an object, got an integer",
                       "/properties/0/value: missing mandatory field 'value'",
                   }));
}

TEST(Json, EscapedPointerSegmentsStayReadable) {
  // A field name is reported as it was sent, so the line can be matched against the input.
  const auto decoded = FromJson<Property>(R"({"name": "a", "value": "b", "x/y": 1})");
  ASSERT_EQ(decoded.report.problems.size(), 1u);
  EXPECT_EQ(decoded.report.problems[0].path, "/x/y");
}

TEST(Json, HumanObstacleInfoNeedsItsDiscriminator) {
  const auto decoded = FromJson<WsRecognitionResult>(R"({"items": [{"position": {"position": [0, 0, 1]}}]})");
  ASSERT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.report.problems[0].ToString(),
            "/items/0/type: missing mandatory field 'type' (\"point\" or \"presence\")");
}

TEST(Json, DecodeAndValidateCombinesBothSteps) {
  const auto decoded = DecodeAndValidate<WorkCommand>(
      R"({"commandId": 1, "workpieceTypeId": 2, "workArea": {"start": {"position": [0, 0, 0]},)"
      R"( "end": {"position": [1, 1, 0]}}})");
  EXPECT_FALSE(decoded.ok());
  EXPECT_EQ(decoded.report.ToString(),
            "/workArea: degenerate area: start and end are equal on the z axis, so the box has no volume\n");
}

TEST(Json, InfersTheMessageType) {
  const std::map<std::string, MessageType> expected = {
      {"work_command.json", MessageType::kWorkCommand},
      {"work_result.json", MessageType::kWorkResult},
      {"workpiece_recognition_result_list.json", MessageType::kWorkpieceRecognitionResultList},
      {"discharge_position_result.json", MessageType::kDischargePositionResult},
      {"area_setting_list.json", MessageType::kAreaSettingList},
      {"ws_recognition_result.json", MessageType::kWsRecognitionResult},
      {"surrounding_recognition_result.json", MessageType::kSurroundingRecognitionResult},
      {"work_command_response.json", MessageType::kWorkCommandResponse},
      {"set_result.json", MessageType::kSetResult},
  };
  for (const auto& [file, type] : expected) {
    EXPECT_EQ(InferMessageType(ReadFile(kData / "good" / file)), type) << file;
  }
  std::string why;
  EXPECT_FALSE(InferMessageType(R"({"colour": 1})", &why).has_value());
  EXPECT_EQ(why,
            "cannot tell the message type from its fields; give --type (one of " + MessageTypeNames() + ")");
}

TEST(Json, EveryGoodSampleIsValid) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(kData / "good")) {
    const std::string text = ReadFile(entry.path());
    const auto type = InferMessageType(text);
    ASSERT_TRUE(type.has_value()) << entry.path();
    const ValidationReport report = ValidateJson(text, *type);
    EXPECT_TRUE(report.ok()) << entry.path() << "\n" << report.ToString();
    ++count;
  }
  EXPECT_GE(count, 9);
}

// tests/data/interface/bad/expected.tsv: "<file>\t<type or infer>\t<line the report must contain>".
TEST(Json, EveryBadSampleIsRejectedWithItsSpecificMessage) {
  std::ifstream table(kData / "bad/expected.tsv");
  std::map<std::string, std::pair<std::string, std::string>> expected;
  for (std::string line; std::getline(table, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string file, type, message;
    std::getline(fields, file, '\t');
    std::getline(fields, type, '\t');
    std::getline(fields, message);
    expected[file] = {type, message};
  }
  int count = 0;
  for (const auto& entry : fs::directory_iterator(kData / "bad")) {
    if (entry.path().extension() != ".json") continue;
    const std::string file = entry.path().filename().string();
    ASSERT_TRUE(expected.count(file)) << file << " has no line in expected.tsv";
    const auto& [type_name, message] = expected[file];
    const std::string text = ReadFile(entry.path());
    std::optional<MessageType> type =
        type_name == "infer" ? InferMessageType(text) : MessageTypeFromString(type_name);
    ASSERT_TRUE(type.has_value()) << file;
    const ValidationReport report = ValidateJson(text, *type);
    EXPECT_FALSE(report.ok()) << file;
    EXPECT_NE(report.ToString().find(message), std::string::npos)
        << file << ": expected '" << message << "' in:\n"
        << report.ToString();
    ++count;
  }
  EXPECT_GE(count, 10);
  EXPECT_EQ(count, static_cast<int>(expected.size())) << "expected.tsv names a sample that does not exist";
}

TEST(Json, GarbageNeverThrows) {
  const char* inputs[] = {"",
                          "null",
                          "{",
                          "[[[[[[[[",
                          "\"\\u0000\"",
                          "{\"commandId\":18446744073709551616}",
                          "{\"workpieces\":[null]}",
                          "{\"intrusions\":[{\"category\":7,\"intruded\":null}]}",
                          "\xff\xfe",
                          "1e999999"};
  for (const char* input : inputs) {
    for (int t = 0; t <= static_cast<int>(MessageType::kArea3D); ++t) {
      EXPECT_NO_THROW((void)ValidateJson(input, static_cast<MessageType>(t))) << input;
      EXPECT_FALSE(ValidateJson(input, static_cast<MessageType>(t)).ok()) << input;
    }
  }
}

}  // namespace
}  // namespace hcm::interface
