// Conversions between the generated protobuf messages (hcm/v1/*.proto) and the interface's types. Private to
// transport/ (the public headers never show protobuf).
//
// ToProto never fails. FromProto checks the shape the proto cannot express — mandatory message fields set,
// enums not UNSPECIFIED or unknown, a HumanObstacleInfo kind set — and adds every problem to `report` as
// "<JSON pointer>: <reason>" with the JSON names of the interface codec ("/workArea: missing mandatory field
// 'workArea'"), below `path`. Meaning (finite numbers, FrameIds, unit quaternions, areas) is checked
// afterwards with the interface's Validate().
#pragma once

#include <string>

#include "hcm/interface/ports.hpp"
#include "hcm/interface/types.hpp"
#include "hcm/interface/validation.hpp"
#include "hcm/v1/function.pb.h"
#include "hcm/v1/subsystems.pb.h"
#include "hcm/v1/types.pb.h"

namespace hcm::transport::convert {

namespace hi = hcm::interface;
namespace pb = ::hcm::v1;

// A copy of `report` with `prefix` put in front of every path ("/start/position" → "/area/start/position").
hi::ValidationReport Prefixed(const hi::ValidationReport& report, const std::string& prefix);

template <hi::FrameKind K>
void ToProto(const hi::BasicPosition<K>& in, pb::Position* out) {
  if (in.frame_id) out->set_frame_id(*in.frame_id);
  out->mutable_position()->Assign(in.position.begin(), in.position.end());
}
template <hi::FrameKind K>
void ToProto(const hi::BasicPose<K>& in, pb::Pose* out) {
  if (in.frame_id) out->set_frame_id(*in.frame_id);
  out->mutable_position()->Assign(in.position.begin(), in.position.end());
  out->mutable_orientation()->Assign(in.orientation.begin(), in.orientation.end());
}
template <hi::FrameKind K>
void FromProto(const pb::Position& in, hi::BasicPosition<K>* out, hi::ValidationReport&,
               const std::string& = "") {
  out->frame_id = in.has_frame_id() ? std::optional<hi::FrameId>(in.frame_id()) : std::nullopt;
  out->position.assign(in.position().begin(), in.position().end());
}
template <hi::FrameKind K>
void FromProto(const pb::Pose& in, hi::BasicPose<K>* out, hi::ValidationReport&, const std::string& = "") {
  out->frame_id = in.has_frame_id() ? std::optional<hi::FrameId>(in.frame_id()) : std::nullopt;
  out->position.assign(in.position().begin(), in.position().end());
  out->orientation.assign(in.orientation().begin(), in.orientation().end());
}

pb::AreaCategory ToProto(hi::AreaCategory in);
pb::WorkCommandResponse ToProto(hi::WorkCommandResponse in);
pb::SetResult ToProto(hi::SetResult in);

void ToProto(const hi::Area3D& in, pb::Area3D* out);
void ToProto(const hi::Property& in, pb::Property* out);
void ToProto(const hi::WorkCommand& in, pb::WorkCommand* out);
void ToProto(const hi::CommandReception& in, pb::WorkCommandReception* out);
void ToProto(const hi::ErrorInfo& in, pb::ErrorInfo* out);
void ToProto(const hi::WorkResult& in, pb::WorkResult* out);
void ToProto(const hi::WorkpieceRecognitionResult& in, pb::WorkpieceRecognitionResult* out);
void ToProto(const hi::WorkpieceRecognitionResultList& in, pb::WorkpieceRecognitionResultList* out);
void ToProto(const hi::DischargePositionResult& in, pb::DischargePositionResult* out);
void ToProto(const hi::AreaSetting& in, pb::AreaSetting* out);
void ToProto(const hi::AreaSettingList& in, pb::AreaSettingList* out);
void ToProto(const hi::HumanObstacleInfo& in, pb::HumanObstacleInfo* out);
void ToProto(const hi::WsRecognitionResult& in, pb::WsRecognitionResult* out);
void ToProto(const hi::IntrusionInfo& in, pb::IntrusionInfo* out);
void ToProto(const hi::SurroundingRecognitionResult& in, pb::SurroundingRecognitionResult* out);

void FromProto(const pb::Area3D& in, hi::Area3D* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::Property& in, hi::Property* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::WorkCommand& in, hi::WorkCommand* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::WorkCommandReception& in, hi::CommandReception* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::ErrorInfo& in, hi::ErrorInfo* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::WorkResult& in, hi::WorkResult* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::WorkpieceRecognitionResult& in, hi::WorkpieceRecognitionResult* out,
               hi::ValidationReport& report, const std::string& path = "");
void FromProto(const pb::WorkpieceRecognitionResultList& in, hi::WorkpieceRecognitionResultList* out,
               hi::ValidationReport& report, const std::string& path = "");
void FromProto(const pb::DischargePositionResult& in, hi::DischargePositionResult* out,
               hi::ValidationReport& report, const std::string& path = "");
void FromProto(const pb::AreaSetting& in, hi::AreaSetting* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::AreaSettingList& in, hi::AreaSettingList* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::HumanObstacleInfo& in, hi::HumanObstacleInfo* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::WsRecognitionResult& in, hi::WsRecognitionResult* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::IntrusionInfo& in, hi::IntrusionInfo* out, hi::ValidationReport& report,
               const std::string& path = "");
void FromProto(const pb::SurroundingRecognitionResult& in, hi::SurroundingRecognitionResult* out,
               hi::ValidationReport& report, const std::string& path = "");
// Enum fields: `path` is the field's own pointer.
void FromProto(pb::AreaCategory in, hi::AreaCategory* out, hi::ValidationReport& report,
               const std::string& path);
void FromProto(pb::SetResult in, hi::SetResult* out, hi::ValidationReport& report, const std::string& path);
void FromProto(pb::WorkCommandResponse in, hi::WorkCommandResponse* out, hi::ValidationReport& report,
               const std::string& path);

}  // namespace hcm::transport::convert
