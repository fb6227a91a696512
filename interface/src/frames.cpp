#include "hcm/interface/frames.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>

namespace hcm::interface {
namespace {

constexpr double kDegree = M_PI / 180.0;

std::string JoinIds(const std::vector<FrameId>& ids) {
  std::ostringstream out;
  for (size_t i = 0; i < ids.size(); ++i) out << (i ? ", " : "") << ids[i];
  return out.str();
}

std::optional<FrameKind> FrameKindFromString(std::string_view text) {
  if (text == "world") return FrameKind::kWorld;
  if (text == "sensor") return FrameKind::kSensor;
  if (text == "workpiece") return FrameKind::kWorkpiece;
  return std::nullopt;
}

}  // namespace

std::string_view ToString(PositionRepresentation r) {
  switch (r) {
    case PositionRepresentation::kCartesianMetres:
      return "cartesian_m";
    case PositionRepresentation::kCartesianMillimetres:
      return "cartesian_mm";
  }
  return "?";
}

std::string_view ToString(OrientationRepresentation r) {
  switch (r) {
    case OrientationRepresentation::kQuaternionXyzw:
      return "quaternion_xyzw";
    case OrientationRepresentation::kEulerZyxRadians:
      return "euler_zyx_rad";
    case OrientationRepresentation::kEulerZyxDegrees:
      return "euler_zyx_deg";
    case OrientationRepresentation::kRotationVector:
      return "rotation_vector";
  }
  return "?";
}

std::optional<PositionRepresentation> PositionRepresentationFromString(std::string_view text) {
  for (auto r : {PositionRepresentation::kCartesianMetres, PositionRepresentation::kCartesianMillimetres}) {
    if (text == ToString(r)) return r;
  }
  return std::nullopt;
}

std::optional<OrientationRepresentation> OrientationRepresentationFromString(std::string_view text) {
  for (auto r : {OrientationRepresentation::kQuaternionXyzw, OrientationRepresentation::kEulerZyxRadians,
                 OrientationRepresentation::kEulerZyxDegrees, OrientationRepresentation::kRotationVector}) {
    if (text == ToString(r)) return r;
  }
  return std::nullopt;
}

int ValueCount(PositionRepresentation) { return 3; }

int ValueCount(OrientationRepresentation r) {
  return r == OrientationRepresentation::kQuaternionXyzw ? 4 : 3;
}

Eigen::Vector3d EulerZyxFromRotation(const Eigen::Matrix3d& R) {
  // R = Rz(y) Ry(p) Rx(r): R(2,0) = -sin p.
  const double sp = std::clamp(-R(2, 0), -1.0, 1.0);
  const double cp = std::hypot(R(0, 0), R(1, 0));
  if (cp > 1e-12) {
    return {std::atan2(R(1, 0), R(0, 0)), std::atan2(sp, cp), std::atan2(R(2, 1), R(2, 2))};
  }
  // Gimbal lock: only yaw ∓ roll is defined; put it all in yaw.
  const double pitch = sp > 0 ? M_PI / 2 : -M_PI / 2;
  return {std::atan2(-R(0, 1), R(1, 1)), pitch, 0.0};
}

Eigen::AlignedBox3d AreaWorldBox(const FrameRegistry& frames, const Area3D& area) {
  const FrameId start_id = frames.Resolve(area.start.frame_id, FrameKind::kWorld);
  const FrameId end_id = frames.Resolve(area.end.frame_id, FrameKind::kWorld);
  const Eigen::Vector3d a = frames.ToVector(start_id, area.start.position);
  const Eigen::Vector3d b = frames.ToVector(end_id, area.end.position);
  Eigen::AlignedBox3d box;
  if (start_id != end_id) {
    // Corners in two frames: the box is axis-aligned in the world frame.
    box.extend(frames.WorldFromFrame(start_id) * a);
    box.extend(frames.WorldFromFrame(end_id) * b);
    return box;
  }
  // Both corners in one frame: the box is axis-aligned in that frame; in the world (which that frame may be
  // rotated against) its hull is the box of its eight corners.
  const Eigen::Isometry3d X_WF = frames.WorldFromFrame(start_id);
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p((corner & 1) ? b.x() : a.x(), (corner & 2) ? b.y() : a.y(),
                            (corner & 4) ? b.z() : a.z());
    box.extend(X_WF * p);
  }
  return box;
}

Eigen::Matrix3d RotationFromEulerZyx(const Eigen::Vector3d& ypr) {
  return (Eigen::AngleAxisd(ypr[0], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(ypr[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(ypr[2], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

FrameRegistry FrameRegistry::Default() {
  FrameRegistry registry;
  FrameDefinition world;
  world.id = 0;
  world.name = "world";
  world.kind = FrameKind::kWorld;
  registry.frames_[0] = world;
  registry.defaults_[FrameKind::kWorld] = 0;
  registry.defaults_[FrameKind::kSensor] = 0;
  registry.defaults_[FrameKind::kWorkpiece] = 0;
  return registry;
}

void FrameRegistry::Add(const FrameDefinition& frame) {
  if (frame.parent) {
    if (*frame.parent == frame.id) {
      throw FrameError("frame " + std::to_string(frame.id) + " ('" + frame.name + "') is its own parent");
    }
    // Walk up from the parent: reaching `frame.id` would make a cycle.
    std::set<FrameId> seen;
    std::optional<FrameId> p = frame.parent;
    while (p) {
      const FrameDefinition* def = Find(*p);
      if (!def) {
        throw FrameError("frame " + std::to_string(frame.id) + " ('" + frame.name + "') has unknown parent " +
                         std::to_string(*p));
      }
      if (*p == frame.id || !seen.insert(*p).second) {
        throw FrameError("frame " + std::to_string(frame.id) + " ('" + frame.name +
                         "') would close a parent cycle");
      }
      p = def->parent;
    }
  }
  frames_[frame.id] = frame;
}

void FrameRegistry::SetDefault(FrameKind kind, FrameId id) {
  const FrameDefinition& def = Get(id);
  // Sensor and workpiece defaults may name a world frame (the "one agreed frame for everything" case); the
  // world default must be a world frame.
  if (kind == FrameKind::kWorld && def.kind != FrameKind::kWorld) {
    throw FrameError("default " + std::string(ToString(kind)) + " frame " + std::to_string(id) + " is a " +
                     std::string(ToString(def.kind)) + " frame");
  }
  defaults_[kind] = id;
}

const FrameDefinition* FrameRegistry::Find(FrameId id) const {
  auto it = frames_.find(id);
  return it == frames_.end() ? nullptr : &it->second;
}

const FrameDefinition& FrameRegistry::Get(FrameId id) const {
  const FrameDefinition* def = Find(id);
  if (!def) throw FrameError("unknown FrameId " + std::to_string(id) + "; registered: " + JoinIds(Ids()));
  return *def;
}

FrameId FrameRegistry::DefaultFor(FrameKind kind) const {
  auto it = defaults_.find(kind);
  if (it == defaults_.end()) {
    throw FrameError("no default FrameId for " + std::string(ToString(kind)) +
                     " frames: the FrameId may not be omitted");
  }
  return it->second;
}

std::vector<FrameId> FrameRegistry::Ids() const {
  std::vector<FrameId> ids;
  for (const auto& [id, _] : frames_) ids.push_back(id);
  return ids;
}

Eigen::Isometry3d FrameRegistry::WorldFromFrame(FrameId id) const {
  const FrameDefinition* def = &Get(id);
  if (def->kind == FrameKind::kWorkpiece) {
    throw FrameError("frame " + std::to_string(id) + " ('" + def->name +
                     "') is a workpiece frame and has no fixed pose in the world");
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  while (def->parent) {  // Add() guarantees the chain ends
    X = def->X_parent_frame * X;
    def = &Get(*def->parent);
  }
  return def->X_parent_frame * X;
}

Eigen::Vector3d FrameRegistry::ToVector(FrameId id, const std::vector<double>& p) const {
  const FrameDefinition& def = Get(id);
  if (static_cast<int>(p.size()) != ValueCount(def.position)) {
    throw FrameError("FrameId " + std::to_string(id) + " (" + std::string(ToString(def.position)) +
                     ") expects " + std::to_string(ValueCount(def.position)) + " position values, got " +
                     std::to_string(p.size()));
  }
  const double scale = def.position == PositionRepresentation::kCartesianMillimetres ? 1e-3 : 1.0;
  return Eigen::Vector3d(p[0], p[1], p[2]) * scale;
}

Eigen::Quaterniond FrameRegistry::ToRotation(FrameId id, const std::vector<double>& o) const {
  const FrameDefinition& def = Get(id);
  if (static_cast<int>(o.size()) != ValueCount(def.orientation)) {
    throw FrameError("FrameId " + std::to_string(id) + " (" + std::string(ToString(def.orientation)) +
                     ") expects " + std::to_string(ValueCount(def.orientation)) +
                     " orientation values, got " + std::to_string(o.size()));
  }
  switch (def.orientation) {
    case OrientationRepresentation::kQuaternionXyzw: {
      Eigen::Quaterniond q(o[3], o[0], o[1], o[2]);  // Eigen's constructor takes w first
      const double n = q.norm();
      if (!(n > 0.0)) throw FrameError("FrameId " + std::to_string(id) + ": zero quaternion");
      q.coeffs() /= n;
      return q;
    }
    case OrientationRepresentation::kEulerZyxRadians:
      return Eigen::Quaterniond(RotationFromEulerZyx({o[0], o[1], o[2]}));
    case OrientationRepresentation::kEulerZyxDegrees:
      return Eigen::Quaterniond(RotationFromEulerZyx(Eigen::Vector3d(o[0], o[1], o[2]) * kDegree));
    case OrientationRepresentation::kRotationVector: {
      const Eigen::Vector3d v(o[0], o[1], o[2]);
      const double angle = v.norm();
      if (angle < 1e-300) return Eigen::Quaterniond::Identity();
      return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
    }
  }
  return Eigen::Quaterniond::Identity();
}

std::vector<double> FrameRegistry::FromVector(FrameId id, const Eigen::Vector3d& p) const {
  const FrameDefinition& def = Get(id);
  const double scale = def.position == PositionRepresentation::kCartesianMillimetres ? 1e3 : 1.0;
  return {p.x() * scale, p.y() * scale, p.z() * scale};
}

std::vector<double> FrameRegistry::FromRotation(FrameId id, const Eigen::Quaterniond& q_in) const {
  const FrameDefinition& def = Get(id);
  const Eigen::Quaterniond q = q_in.normalized();
  switch (def.orientation) {
    case OrientationRepresentation::kQuaternionXyzw:
      return {q.x(), q.y(), q.z(), q.w()};
    case OrientationRepresentation::kEulerZyxRadians: {
      const Eigen::Vector3d e = EulerZyxFromRotation(q.toRotationMatrix());
      return {e[0], e[1], e[2]};
    }
    case OrientationRepresentation::kEulerZyxDegrees: {
      const Eigen::Vector3d e = EulerZyxFromRotation(q.toRotationMatrix()) / kDegree;
      return {e[0], e[1], e[2]};
    }
    case OrientationRepresentation::kRotationVector: {
      const Eigen::AngleAxisd aa(q);
      const Eigen::Vector3d v = aa.axis() * aa.angle();
      return {v[0], v[1], v[2]};
    }
  }
  return {};
}

namespace {

FrameRegistry FromYamlNode(const YAML::Node& root, const std::string& source) {
  auto fail = [&](const std::string& key, const std::string& why) -> FrameError {
    return FrameError(source + ": " + key + ": " + why);
  };
  if (!root.IsMap()) throw fail("(top level)", "expected a mapping with 'frames' and 'defaults'");
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (key != "frames" && key != "defaults")
      throw fail(key, "unknown key (expected 'frames' or 'defaults')");
  }
  const YAML::Node frames = root["frames"];
  if (!frames || !frames.IsSequence() || frames.size() == 0) {
    throw fail("frames", "expected a non-empty list of frames");
  }
  FrameRegistry registry;
  // Parents may be listed after their children: add in passes until nothing changes.
  std::vector<FrameDefinition> pending;
  std::set<FrameId> ids;
  for (size_t i = 0; i < frames.size(); ++i) {
    const YAML::Node f = frames[i];
    const std::string where = "frames[" + std::to_string(i) + "]";
    if (!f.IsMap()) throw fail(where, "expected a mapping");
    FrameDefinition def;
    try {
      if (!f["id"]) throw fail(where + ".id", "missing");
      const long long id = f["id"].as<long long>();
      if (id < 0) throw fail(where + ".id", "must be a non-negative integer");
      def.id = static_cast<FrameId>(id);
      if (!ids.insert(def.id).second)
        throw fail(where + ".id", "duplicate FrameId " + std::to_string(def.id));
      def.name = f["name"] ? f["name"].as<std::string>() : "frame" + std::to_string(def.id);
      const std::string kind = f["kind"] ? f["kind"].as<std::string>() : "world";
      auto k = FrameKindFromString(kind);
      if (!k) throw fail(where + ".kind", "unknown kind '" + kind + "' (world, sensor or workpiece)");
      def.kind = *k;
      if (f["position"]) {
        auto r = PositionRepresentationFromString(f["position"].as<std::string>());
        if (!r) throw fail(where + ".position", "unknown representation (cartesian_m or cartesian_mm)");
        def.position = *r;
      }
      if (f["orientation"]) {
        auto r = OrientationRepresentationFromString(f["orientation"].as<std::string>());
        if (!r) {
          throw fail(
              where + ".orientation",
              "unknown representation (quaternion_xyzw, euler_zyx_rad, euler_zyx_deg or rotation_vector)");
        }
        def.orientation = *r;
      }
      if (f["parent"]) def.parent = f["parent"].as<FrameId>();
      if (f["pose"]) {
        const YAML::Node pose = f["pose"];
        const auto p = pose["position"].as<std::vector<double>>();
        const auto q = pose["orientation"].as<std::vector<double>>();
        if (p.size() != 3) throw fail(where + ".pose.position", "expected 3 values [x, y, z] in m");
        if (q.size() != 4) throw fail(where + ".pose.orientation", "expected a quaternion [x, y, z, w]");
        Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
        if (std::abs(quat.norm() - 1.0) > kUnitQuaternionTolerance) {
          throw fail(where + ".pose.orientation", "not a unit quaternion");
        }
        def.X_parent_frame = Eigen::Isometry3d::Identity();
        def.X_parent_frame.linear() = quat.normalized().toRotationMatrix();
        def.X_parent_frame.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
        if (!def.parent) throw fail(where + ".pose", "a pose needs a parent frame");
      }
    } catch (const YAML::Exception& e) {
      throw fail(where, std::string("malformed value: ") + e.what());
    }
    pending.push_back(def);
  }
  while (!pending.empty()) {
    std::vector<FrameDefinition> next;
    for (const auto& def : pending) {
      if (def.parent && !registry.Contains(*def.parent)) {
        next.push_back(def);
      } else {
        registry.Add(def);
      }
    }
    if (next.size() == pending.size()) {
      const auto& def = next.front();
      throw fail("frames (id " + std::to_string(def.id) + ")",
                 "unknown parent " + std::to_string(*def.parent) + " or a parent cycle");
    }
    pending = std::move(next);
  }
  const YAML::Node defaults = root["defaults"];
  const FrameId first = registry.Ids().front();
  for (FrameKind kind : {FrameKind::kWorld, FrameKind::kSensor, FrameKind::kWorkpiece}) {
    const std::string name(ToString(kind));
    if (defaults && defaults[name]) {
      try {
        registry.SetDefault(kind, defaults[name].as<FrameId>());
      } catch (const FrameError& e) {
        throw fail("defaults." + name, e.what());
      } catch (const YAML::Exception& e) {
        throw fail("defaults." + name, "expected a FrameId");
      }
    } else if (kind == FrameKind::kWorld) {
      registry.SetDefault(kind, first);
    }
  }
  return registry;
}

}  // namespace

FrameRegistry FrameRegistry::FromYamlString(const std::string& text) {
  try {
    return FromYamlNode(YAML::Load(text), "<frames yaml>");
  } catch (const YAML::Exception& e) {
    throw FrameError(std::string("<frames yaml>: not valid YAML: ") + e.what());
  }
}

FrameRegistry FrameRegistry::FromYamlFile(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw FrameError(path + ": cannot open the frame registry file");
  } catch (const YAML::Exception& e) {
    throw FrameError(path + ": not valid YAML: " + e.what());
  }
  return FromYamlNode(root, path);
}

}  // namespace hcm::interface
