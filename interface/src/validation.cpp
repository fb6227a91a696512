#include "hcm/interface/validation.hpp"

#include <cmath>
#include <map>
#include <sstream>

namespace hcm::interface {
namespace {

using Severity = Problem::Severity;

const FrameRegistry& Frames(const ValidationContext& context) {
  static const FrameRegistry kDefault = FrameRegistry::Default();
  return context.frames ? *context.frames : kDefault;
}

std::string Join(const std::string& path, const std::string& field) { return path + "/" + field; }

// The frame a value's FrameId stands for; nullptr after reporting why there is none or it does not fit.
const FrameDefinition* CheckFrame(std::optional<FrameId> id, FrameKind kind, const std::string& path,
                                  const ValidationContext& context, ValidationReport& out) {
  const FrameRegistry& frames = Frames(context);
  FrameId resolved = 0;
  if (id) {
    resolved = *id;
  } else {
    try {
      resolved = frames.DefaultFor(kind);
    } catch (const FrameError&) {
      out.Add(Join(path, "frameId"), "missing: there is no agreed default " + std::string(ToString(kind)) +
                                         " frame, so the FrameId must be given");
      return nullptr;
    }
  }
  const FrameDefinition* def = frames.Find(resolved);
  if (!def) {
    std::ostringstream ids;
    const auto all = frames.Ids();
    for (size_t i = 0; i < all.size(); ++i) ids << (i ? ", " : "") << all[i];
    out.Add(Join(path, "frameId"),
            "unknown FrameId " + std::to_string(resolved) + " (registered: " + ids.str() + ")");
    return nullptr;
  }
  // A value must be expressed in a frame of its kind; the registry's agreed default of a kind always counts
  // as that kind (the one-frame-for-everything agreement).
  const bool is_default = [&] {
    try {
      return frames.DefaultFor(kind) == resolved;
    } catch (const FrameError&) {
      return false;
    }
  }();
  if (def->kind != kind && !is_default) {
    out.Add(Join(path, "frameId"), "FrameId " + std::to_string(resolved) + " ('" + def->name + "') is a " +
                                       std::string(ToString(def->kind)) + " frame, but a " +
                                       std::string(ToString(kind)) + " frame is required here");
    return nullptr;
  }
  return def;
}

// Checks finiteness of every value and the count the representation expects. Returns true when usable.
bool CheckValues(const std::vector<double>& values, int expected, std::string_view representation,
                 const std::string& path, ValidationReport& out) {
  bool ok = true;
  if (static_cast<int>(values.size()) != expected) {
    out.Add(path, "expected " + std::to_string(expected) + " values for " + std::string(representation) +
                      ", got " + std::to_string(values.size()));
    ok = false;
  }
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      out.Add(Join(path, std::to_string(i)),
              std::isnan(values[i]) ? "NaN is not a coordinate" : "infinite value is not a coordinate");
      ok = false;
    }
  }
  return ok;
}

template <FrameKind K>
bool CheckPosition(const BasicPosition<K>& p, const std::string& path, const ValidationContext& context,
                   ValidationReport& out) {
  const FrameDefinition* def = CheckFrame(p.frame_id, K, path, context, out);
  if (!def) {
    CheckValues(p.position, static_cast<int>(p.position.size()), "", Join(path, "position"), out);
    return false;
  }
  return CheckValues(p.position, ValueCount(def->position), ToString(def->position), Join(path, "position"),
                     out);
}

template <FrameKind K>
void CheckPose(const BasicPose<K>& p, const std::string& path, const ValidationContext& context,
               ValidationReport& out) {
  const FrameDefinition* def = CheckFrame(p.frame_id, K, path, context, out);
  if (!def) return;
  CheckValues(p.position, ValueCount(def->position), ToString(def->position), Join(path, "position"), out);
  const std::string opath = Join(path, "orientation");
  if (CheckValues(p.orientation, ValueCount(def->orientation), ToString(def->orientation), opath, out) &&
      def->orientation == OrientationRepresentation::kQuaternionXyzw) {
    const auto& q = p.orientation;
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (std::abs(norm - 1.0) > kUnitQuaternionTolerance) {
      std::ostringstream why;
      why << "not a unit quaternion [x, y, z, w]: norm " << norm << " (allowed 1 ± "
          << kUnitQuaternionTolerance << ")";
      out.Add(opath, why.str());
    }
  }
}

void CheckArea(const Area3D& area, const std::string& path, const ValidationContext& context,
               ValidationReport& out) {
  const bool start_ok = CheckPosition(area.start, Join(path, "start"), context, out);
  const bool end_ok = CheckPosition(area.end, Join(path, "end"), context, out);
  if (!start_ok || !end_ok) return;
  const FrameRegistry& frames = Frames(context);
  const FrameId start_frame = frames.Resolve(area.start.frame_id, FrameKind::kWorld);
  const FrameId end_frame = frames.Resolve(area.end.frame_id, FrameKind::kWorld);
  if (start_frame != end_frame) {
    out.Add(path, "start (FrameId " + std::to_string(start_frame) + ") and end (FrameId " +
                      std::to_string(end_frame) +
                      ") must use one FrameId: the box is axis-aligned in that frame");
    return;
  }
  const Eigen::Vector3d s = frames.ToVector(area.start);
  const Eigen::Vector3d e = frames.ToVector(area.end);
  static constexpr const char* kAxes[] = {"x", "y", "z"};
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(e[axis] - s[axis]) < kMinAreaExtent) {
      out.Add(path, std::string("degenerate area: start and end are equal on the ") + kAxes[axis] +
                        " axis, so the box has no volume");
    } else if (e[axis] < s[axis]) {
      out.Add(
          path,
          std::string("inverted area: end is below start on the ") + kAxes[axis] + " axis" +
              (context.strict_area_order ? "" : " (accepted as the same box; the spec allows any diagonal)"),
          context.strict_area_order ? Severity::kError : Severity::kWarning);
    }
  }
}

void CheckFinite(double value, const std::string& path, const char* what, ValidationReport& out) {
  if (!std::isfinite(value)) out.Add(path, std::string(what) + " must be a finite number");
}

void CheckWorkpieceType(WorkpieceTypeId id, const std::string& path, const ValidationContext& context,
                        ValidationReport& out) {
  if (context.known_workpiece_types && context.known_workpiece_types->count(id) == 0) {
    std::ostringstream known;
    size_t i = 0;
    for (auto k : *context.known_workpiece_types) known << (i++ ? ", " : "") << k;
    out.Add(path, "unknown workpiece type " + std::to_string(id) + " (known: " + known.str() + ")");
  }
}

void CheckErrorInfo(const ErrorInfo& e, const std::string& path, ValidationReport& out) {
  if (e.message.empty()) out.Add(Join(path, "message"), "must say what went wrong (empty message)");
}

void CheckRecognition(const WorkpieceRecognitionResult& r, const std::string& path,
                      const ValidationContext& context, ValidationReport& out) {
  CheckWorkpieceType(r.workpiece_type_id, Join(path, "workpieceTypeId"), context, out);
  CheckPose(r.pose, Join(path, "pose"), context, out);
  if (r.grasp_pose) CheckPose(*r.grasp_pose, Join(path, "graspPose"), context, out);
  if (r.graspability) CheckFinite(*r.graspability, Join(path, "graspability"), "graspability", out);
}

void CheckObstacle(const HumanObstacleInfo& item, const std::string& path, const ValidationContext& context,
                   ValidationReport& out) {
  if (const auto* point = std::get_if<PointInfo>(&item)) {
    CheckPosition(point->position, Join(path, "position"), context, out);
  } else {
    CheckArea(std::get<PresenceInfo>(item).area, Join(path, "area"), context, out);
  }
}

}  // namespace

std::string Problem::ToString() const {
  return (severity == Severity::kWarning ? "warning: " : "") + (path.empty() ? std::string("/") : path) +
         ": " + reason;
}

bool ValidationReport::ok() const { return error_count() == 0; }

int ValidationReport::error_count() const {
  int n = 0;
  for (const auto& p : problems) n += p.severity == Severity::kError;
  return n;
}

std::string ValidationReport::ToString() const {
  std::string text;
  for (Severity severity : {Severity::kError, Severity::kWarning}) {
    for (const auto& p : problems) {
      if (p.severity == severity) text += p.ToString() + "\n";
    }
  }
  return text;
}

void ValidationReport::Add(std::string path, std::string reason, Severity severity) {
  problems.push_back({std::move(path), std::move(reason), severity});
}

void ValidationReport::Append(const ValidationReport& other) {
  problems.insert(problems.end(), other.problems.begin(), other.problems.end());
}

#define HCM_VALIDATE_WITH(Type, body)                                              \
  ValidationReport Validate(const Type& value, const ValidationContext& context) { \
    ValidationReport out;                                                          \
    [[maybe_unused]] const std::string path;                                       \
    (void)context;                                                                 \
    body;                                                                          \
    return out;                                                                    \
  }

HCM_VALIDATE_WITH(WorldPosition, CheckPosition(value, path, context, out))
HCM_VALIDATE_WITH(SensorPosition, CheckPosition(value, path, context, out))
HCM_VALIDATE_WITH(WorldPose, CheckPose(value, path, context, out))
HCM_VALIDATE_WITH(SensorPose, CheckPose(value, path, context, out))
HCM_VALIDATE_WITH(WorkpiecePose, CheckPose(value, path, context, out))
HCM_VALIDATE_WITH(Area3D, CheckArea(value, path, context, out))
HCM_VALIDATE_WITH(ErrorInfo, CheckErrorInfo(value, path, out))
HCM_VALIDATE_WITH(WorkpieceRecognitionResult, CheckRecognition(value, path, context, out))
HCM_VALIDATE_WITH(PointInfo, CheckObstacle(value, path, context, out))
HCM_VALIDATE_WITH(PresenceInfo, CheckObstacle(value, path, context, out))
HCM_VALIDATE_WITH(AreaSetting, CheckArea(value.area, "/area", context, out))
HCM_VALIDATE_WITH(IntrusionInfo, (void)value)
#undef HCM_VALIDATE_WITH

ValidationReport Validate(const Property& value, const ValidationContext&) {
  ValidationReport out;
  if (value.name.empty()) out.Add("/name", "a property needs a name");
  return out;
}

ValidationReport Validate(const WorkCommand& value, const ValidationContext& context) {
  ValidationReport out;
  CheckWorkpieceType(value.workpiece_type_id, "/workpieceTypeId", context, out);
  CheckArea(value.work_area, "/workArea", context, out);
  if (value.discharge_candidate_area) {
    CheckArea(*value.discharge_candidate_area, "/dischargeCandidateArea", context, out);
  }
  if (value.discharge_pose) CheckPose(*value.discharge_pose, "/dischargePose", context, out);
  std::map<std::string, size_t> seen;
  for (size_t i = 0; i < value.properties.size(); ++i) {
    const std::string path = "/properties/" + std::to_string(i);
    const Property& property = value.properties[i];
    if (property.name.empty()) out.Add(path + "/name", "a property needs a name");
    auto [it, inserted] = seen.emplace(property.name, i);
    if (!inserted && !property.name.empty()) {
      out.Add(path + "/name", "duplicate property '" + property.name + "' (first at /properties/" +
                                  std::to_string(it->second) + ")");
    }
  }
  return out;
}

ValidationReport Validate(const WorkResult& value, const ValidationContext&) {
  ValidationReport out;
  if (!std::isfinite(value.cycle_time) || value.cycle_time < 0) {
    out.Add("/cycleTime", "must be a finite, non-negative time in seconds");
  }
  for (size_t i = 0; i < value.errors.size(); ++i) {
    CheckErrorInfo(value.errors[i], "/errors/" + std::to_string(i), out);
  }
  if (!value.success && value.errors.empty()) {
    out.Add("/errors", "a failed work result should say why (no ErrorInfo)", Severity::kWarning);
  }
  return out;
}

ValidationReport Validate(const WorkpieceRecognitionResultList& value, const ValidationContext& context) {
  ValidationReport out;
  for (size_t i = 0; i < value.workpieces.size(); ++i) {
    CheckRecognition(value.workpieces[i], "/workpieces/" + std::to_string(i), context, out);
  }
  return out;
}

ValidationReport Validate(const DischargePositionResult& value, const ValidationContext& context) {
  ValidationReport out;
  CheckPose(value.discharge_pose, "/dischargePose", context, out);
  if (value.confidence) CheckFinite(*value.confidence, "/confidence", "confidence", out);
  return out;
}

ValidationReport Validate(const AreaSettingList& value, const ValidationContext& context) {
  ValidationReport out;
  for (size_t i = 0; i < value.settings.size(); ++i) {
    CheckArea(value.settings[i].area, "/settings/" + std::to_string(i) + "/area", context, out);
  }
  return out;
}

ValidationReport Validate(const WsRecognitionResult& value, const ValidationContext& context) {
  ValidationReport out;
  for (size_t i = 0; i < value.items.size(); ++i) {
    CheckObstacle(value.items[i], "/items/" + std::to_string(i), context, out);
  }
  return out;
}

ValidationReport Validate(const SurroundingRecognitionResult& value, const ValidationContext&) {
  ValidationReport out;
  if (value.intrusions.empty()) {
    out.Add("/intrusions",
            "must carry at least one IntrusionInfo: that is how the surrounding subsystem shows it is alive");
  }
  std::map<AreaCategory, std::pair<bool, size_t>> seen;
  for (size_t i = 0; i < value.intrusions.size(); ++i) {
    const IntrusionInfo& info = value.intrusions[i];
    auto [it, inserted] = seen.emplace(info.category, std::make_pair(info.intruded, i));
    if (!inserted && it->second.first != info.intruded) {
      out.Add("/intrusions/" + std::to_string(i),
              "contradicts /intrusions/" + std::to_string(it->second.second) + ": category '" +
                  std::string(ToString(info.category)) + "' is reported both intruded and clear");
    }
  }
  return out;
}

}  // namespace hcm::interface
