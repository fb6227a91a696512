// Validation of the spec's types: every problem, with the JSON pointer of the offending field and a reason.
//
// Decoding (json.hpp) checks the shape of a message (fields, types, ranges of integers); validation checks
// its meaning: finite numbers, the number of values the FrameId's representation expects, unit quaternions,
// known FrameIds, non-degenerate areas, known workpiece types, the spec's multiplicities. Both report the
// same Problem type, so `hcm validate` prints one line per problem either way.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "hcm/interface/frames.hpp"
#include "hcm/interface/types.hpp"

namespace hcm::interface {

struct Problem {
  enum class Severity {
    kError,    // the message must be rejected
    kWarning,  // accepted, but probably not what the sender meant (e.g. an area given end → start)
  };
  std::string path;  // JSON pointer (RFC 6901) of the field, e.g. "/workArea/start/position/2"; "" = whole
  std::string reason;
  Severity severity = Severity::kError;

  std::string ToString() const;  // "<path>: <reason>" (with "warning: " before warnings)
  friend bool operator==(const Problem&, const Problem&) = default;
};

// The outcome of decoding and/or validating one message.
struct ValidationReport {
  std::vector<Problem> problems;

  bool ok() const;  // true when there is no error (warnings allowed)
  int error_count() const;
  // One problem per line, errors first in the order found.
  std::string ToString() const;
  void Add(std::string path, std::string reason, Problem::Severity severity = Problem::Severity::kError);
  void Append(const ValidationReport& other);
};

// What validation checks against. Without a registry, FrameRegistry::Default() (FrameId 0 = world, metres,
// quaternion [x, y, z, w], the default for every kind) is used.
struct ValidationContext {
  const FrameRegistry* frames = nullptr;
  // The workpiece type IDs the work detection subsystem knows; nullptr = not checked.
  const std::set<WorkpieceTypeId>* known_workpiece_types = nullptr;
  // Reject areas whose start is above its end on an axis instead of only warning about them.
  bool strict_area_order = false;
};

// Degenerate-area tolerance: an Area3D thinner than this on an axis (after conversion to metres) is rejected.
inline constexpr double kMinAreaExtent = 1e-9;

ValidationReport Validate(const WorldPosition& value, const ValidationContext& context = {});
ValidationReport Validate(const SensorPosition& value, const ValidationContext& context = {});
ValidationReport Validate(const WorldPose& value, const ValidationContext& context = {});
ValidationReport Validate(const SensorPose& value, const ValidationContext& context = {});
ValidationReport Validate(const WorkpiecePose& value, const ValidationContext& context = {});
ValidationReport Validate(const Area3D& value, const ValidationContext& context = {});
ValidationReport Validate(const Property& value, const ValidationContext& context = {});
ValidationReport Validate(const WorkCommand& value, const ValidationContext& context = {});
ValidationReport Validate(const ErrorInfo& value, const ValidationContext& context = {});
ValidationReport Validate(const WorkResult& value, const ValidationContext& context = {});
ValidationReport Validate(const WorkpieceRecognitionResult& value, const ValidationContext& context = {});
ValidationReport Validate(const WorkpieceRecognitionResultList& value, const ValidationContext& context = {});
ValidationReport Validate(const DischargePositionResult& value, const ValidationContext& context = {});
ValidationReport Validate(const AreaSetting& value, const ValidationContext& context = {});
ValidationReport Validate(const AreaSettingList& value, const ValidationContext& context = {});
ValidationReport Validate(const PointInfo& value, const ValidationContext& context = {});
ValidationReport Validate(const PresenceInfo& value, const ValidationContext& context = {});
ValidationReport Validate(const WsRecognitionResult& value, const ValidationContext& context = {});
ValidationReport Validate(const IntrusionInfo& value, const ValidationContext& context = {});
ValidationReport Validate(const SurroundingRecognitionResult& value, const ValidationContext& context = {});

}  // namespace hcm::interface
