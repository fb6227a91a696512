// The data types of the RRI Human-Collaborative Manipulation Function interface specification v1.0,
// sections 2.4.1 (data types), 2.4.2 (continuously communicated data) and 2.4.3 (operation results), as plain
// C++ value types. Names follow the English working translation; JSON field names are the same names in
// lowerCamelCase (see json.hpp and docs/interface.md).
//
// These types carry numbers exactly as they cross the boundary: what the numbers of a Position or Pose mean
// (metres or millimetres, quaternion or Euler angles, which frame) is defined by its FrameId through a
// FrameRegistry (frames.hpp). Nothing here is validated on construction; call Validate() (validation.hpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace hcm::interface {

// The spec's "unlimited natural": a non-negative integer. 64 bits are enough for every ID in practice; the
// JSON codec rejects negative or larger values with a message.
using Natural = std::uint64_t;
using FrameId = Natural;
using CommandId = Natural;
using WorkpieceTypeId = Natural;
using SubsystemId = Natural;

// Frame kinds tag the spec's derived types (WorldPosition, SensorPose, ...) so that a pose in a sensor frame
// cannot be passed where a world pose is expected. The kind also tells which default FrameId an omitted
// FrameId stands for.
enum class FrameKind {
  kWorld,      // relative to the origin of the work area, agreed beforehand with the integrator
  kSensor,     // relative to a work-detection / discharge-detection / WS sensor (which one: the FrameId)
  kWorkpiece,  // relative to the origin of a workpiece model
};

std::string_view ToString(FrameKind kind);

// Position (位置): ordered numbers whose meaning the FrameId defines. For the Cartesian representations these
// are three numbers x, y, z.
template <FrameKind Kind>
struct BasicPosition {
  static constexpr FrameKind kKind = Kind;
  std::optional<FrameId> frame_id;  // absent: the registry's agreed default for this frame kind
  std::vector<double> position;

  friend bool operator==(const BasicPosition&, const BasicPosition&) = default;
};

// Pose (位置・姿勢): position and orientation, both defined by the FrameId (e.g. metres and quaternion
// [x, y, z, w], or millimetres and Euler ZYX angles in degrees).
template <FrameKind Kind>
struct BasicPose {
  static constexpr FrameKind kKind = Kind;
  std::optional<FrameId> frame_id;
  std::vector<double> position;
  std::vector<double> orientation;

  friend bool operator==(const BasicPose&, const BasicPose&) = default;
};

using WorldPosition = BasicPosition<FrameKind::kWorld>;
using SensorPosition = BasicPosition<FrameKind::kSensor>;
using WorldPose = BasicPose<FrameKind::kWorld>;
using SensorPose = BasicPose<FrameKind::kSensor>;
using WorkpiecePose = BasicPose<FrameKind::kWorkpiece>;

// Area3D (3Dエリア): a region given by two points on a diagonal; with Cartesian points, an axis-aligned
// box of the frame. Any two diagonal points are valid (the spec does not order them); validation rejects
// a degenerate box (start == end on an axis) and warns of an "inverted" one (start > end on an axis).
struct Area3D {
  WorldPosition start;
  WorldPosition end;

  friend bool operator==(const Area3D&, const Area3D&) = default;
};

// Property (プロパティ): extra information on a work command. The usable names are agreed beforehand; the
// function documents the ones it understands (arm, speed, grasp) and rejects others.
struct Property {
  std::string name;
  std::string value;

  friend bool operator==(const Property&, const Property&) = default;
};

// WorkCommand (作業指令), upper application → function.
struct WorkCommand {
  CommandId command_id = 0;
  WorkpieceTypeId workpiece_type_id = 0;
  Area3D work_area;                                // where the workpieces are (e.g. the bin)
  std::optional<Area3D> discharge_candidate_area;  // where to put it, for the discharge detection subsystem
  std::optional<WorldPose> discharge_pose;         // destination, when there is no discharge detection
  std::vector<Property> properties;

  friend bool operator==(const WorkCommand&, const WorkCommand&) = default;
};

// ErrorInfo (エラー情報): why a work failed, and which subsystem caused it (subsystem_ids.hpp).
struct ErrorInfo {
  SubsystemId subsystem_id = 0;
  std::string message;

  friend bool operator==(const ErrorInfo&, const ErrorInfo&) = default;
};

// WorkResult (作業結果), function → upper application. Exactly one per received work command.
struct WorkResult {
  CommandId command_id = 0;
  bool success = false;
  double cycle_time = 0.0;  // s, from receiving the command to completing (or abandoning) the work
  std::vector<ErrorInfo> errors;

  friend bool operator==(const WorkResult&, const WorkResult&) = default;
};

// WorkpieceRecognitionResult (ワーク認識結果), from the work detection subsystem.
struct WorkpieceRecognitionResult {
  WorkpieceTypeId workpiece_type_id = 0;
  SensorPose pose;                          // the workpiece in the work-detection sensor's frame
  std::optional<WorkpiecePose> grasp_pose;  // end-effector (TCP) pose for grasping, in the workpiece frame
  std::optional<double> graspability;       // larger = easier to grasp (hcm's detector uses [0, 1])

  friend bool operator==(const WorkpieceRecognitionResult&, const WorkpieceRecognitionResult&) = default;
};

struct WorkpieceRecognitionResultList {
  std::vector<WorkpieceRecognitionResult> workpieces;  // 0..N

  friend bool operator==(const WorkpieceRecognitionResultList&,
                         const WorkpieceRecognitionResultList&) = default;
};

// DischargePositionResult (排出位置検出結果), from the discharge position detection subsystem.
struct DischargePositionResult {
  SensorPose discharge_pose;         // in the discharge-detection sensor's frame
  std::optional<double> confidence;  // likelihood of the pose when the subsystem can judge it ([0, 1])

  friend bool operator==(const DischargePositionResult&, const DischargePositionResult&) = default;
};

// AreaCategory (エリア区分). Ordered by risk: a larger value is a more dangerous area.
enum class AreaCategory {
  kSafe = 0,     // no risk of contact; the manipulator moves normally
  kCaution = 1,  // low but not negligible risk; typically slows down
  kWarning = 2,  // high risk; typically slows down further
  kDanger = 3,   // contact almost certain; typically stops
};
inline constexpr int kAreaCategoryCount = 4;

std::string_view ToString(AreaCategory category);  // "safe", "caution", "warning", "danger"
std::optional<AreaCategory> AreaCategoryFromString(std::string_view text);

// AreaSetting (エリア設定) and AreaSettingList, function → surrounding recognition ("set monitoring areas").
struct AreaSetting {
  Area3D area;
  AreaCategory category = AreaCategory::kSafe;

  friend bool operator==(const AreaSetting&, const AreaSetting&) = default;
};

struct AreaSettingList {
  std::vector<AreaSetting> settings;  // 0..N; one category may be set on several areas

  friend bool operator==(const AreaSettingList&, const AreaSettingList&) = default;
};

// HumanObstacleInfo (abstract in the spec) has two concrete kinds.
// PointInfo (点情報): one point of a person or obstacle (a cloud point, a depth pixel, an LRF return).
struct PointInfo {
  SensorPosition position;  // in the WS sensor's frame

  friend bool operator==(const PointInfo&, const PointInfo&) = default;
};

// PresenceInfo (人・障害物有無): whether a person or obstacle is inside an area.
struct PresenceInfo {
  Area3D area;
  bool present = false;

  friend bool operator==(const PresenceInfo&, const PresenceInfo&) = default;
};

using HumanObstacleInfo = std::variant<PointInfo, PresenceInfo>;

// WsRecognitionResult (WS内認識結果), streamed by the WS environment recognition subsystem.
struct WsRecognitionResult {
  std::vector<HumanObstacleInfo> items;  // 0..N

  friend bool operator==(const WsRecognitionResult&, const WsRecognitionResult&) = default;
};

// IntrusionInfo (侵入物有無情報): whether something intruded into the areas of one category.
struct IntrusionInfo {
  AreaCategory category = AreaCategory::kSafe;
  bool intruded = false;

  friend bool operator==(const IntrusionInfo&, const IntrusionInfo&) = default;
};

// SurroundingRecognitionResult (周辺環境認識結果), streamed by the surrounding recognition subsystem. Every
// message carries at least one entry: that is how the subsystem shows it is alive (validation enforces 1..N).
struct SurroundingRecognitionResult {
  std::vector<IntrusionInfo> intrusions;  // 1..N

  friend bool operator==(const SurroundingRecognitionResult&, const SurroundingRecognitionResult&) = default;
};

// WorkCommandResponse (作業指令応答): the reception state of a work command, not the result of the work.
enum class WorkCommandResponse {
  kReceived,    // accepted; exactly one WorkResult will follow
  kBusy,        // another command is running; may be accepted after it finishes
  kFatalError,  // cannot operate (hardware fault, emergency stop); needs recovery before new commands
};
std::string_view ToString(WorkCommandResponse response);  // "received", "busy", "fatalError"
std::optional<WorkCommandResponse> WorkCommandResponseFromString(std::string_view text);

// SetResult (設定結果) of "set monitoring areas".
enum class SetResult {
  kSucceeded,  // all areas were set
  kFailed,     // some could not be set
};
std::string_view ToString(SetResult result);  // "succeeded", "failed"
std::optional<SetResult> SetResultFromString(std::string_view text);

}  // namespace hcm::interface
