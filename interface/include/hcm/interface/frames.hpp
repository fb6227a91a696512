// FrameId registry: what the numbers of a Position or Pose mean.
//
// The spec lets a FrameId name a coordinate system *and* a representation (Cartesian, polar, units, Euler
// angles, quaternion, ...), agreed beforehand between the function and its neighbours. A FrameRegistry holds
// that agreement: FrameId → frame (world, a named sensor, a workpiece), its parent frame and pose, and the
// representation of positions and orientations expressed in it. Conversions between the wire numbers and
// Eigen::Isometry3d (SI: metres, radians) are exact up to floating point (tested round trips ≤ 1e-12).
//
// Conventions: X_AB is the pose of frame B in frame A. Quaternions on the wire are [x, y, z, w]. Euler ZYX
// angles are [yaw, pitch, roll] with R = Rz(yaw) · Ry(pitch) · Rx(roll) (intrinsic z-y'-x'').
#pragma once

#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hcm/interface/types.hpp"

namespace hcm::interface {

// How the numbers of a position are to be read.
enum class PositionRepresentation {
  kCartesianMetres,       // [x, y, z] in m
  kCartesianMillimetres,  // [x, y, z] in mm
};

// How the numbers of an orientation are to be read.
enum class OrientationRepresentation {
  kQuaternionXyzw,   // [x, y, z, w], unit norm (within kUnitQuaternionTolerance)
  kEulerZyxRadians,  // [yaw, pitch, roll] in rad, R = Rz · Ry · Rx
  kEulerZyxDegrees,  // [yaw, pitch, roll] in degrees
  kRotationVector,   // [rx, ry, rz]: axis × angle, in rad
};

// A quaternion whose norm differs from 1 by more than this is rejected by validation (it is normalised on
// conversion otherwise): 1e-4 admits values typed with 4–5 significant digits and float32 round-off.
inline constexpr double kUnitQuaternionTolerance = 1e-4;

std::string_view ToString(PositionRepresentation representation);  // "cartesian_m", "cartesian_mm"
std::string_view ToString(
    OrientationRepresentation representation);  // "quaternion_xyzw", "euler_zyx_rad", ...
std::optional<PositionRepresentation> PositionRepresentationFromString(std::string_view text);
std::optional<OrientationRepresentation> OrientationRepresentationFromString(std::string_view text);

// Number of values a position / orientation in this representation has.
int ValueCount(PositionRepresentation representation);
int ValueCount(OrientationRepresentation representation);

// One registered FrameId.
struct FrameDefinition {
  FrameId id = 0;
  std::string name;  // e.g. "world", "bin_camera", "workpiece"
  FrameKind kind = FrameKind::kWorld;
  // Parent frame and X_parent_this, for world and sensor frames: lets sensor data be brought into the world.
  // Absent for the root (a world frame) and for workpiece frames, whose pose comes with each detection.
  std::optional<FrameId> parent;
  Eigen::Isometry3d X_parent_frame = Eigen::Isometry3d::Identity();
  PositionRepresentation position = PositionRepresentation::kCartesianMetres;
  OrientationRepresentation orientation = OrientationRepresentation::kQuaternionXyzw;
};

// Thrown by FrameRegistry for caller mistakes (unknown FrameId, wrong value count, malformed YAML). The
// message names the FrameId or YAML key and says what was expected.
class FrameError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class FrameRegistry {
 public:
  // A registry with one frame: FrameId 0, "world", metres + quaternion [x, y, z, w], the default for every
  // frame kind (the common case where all parties agreed on one frame).
  static FrameRegistry Default();

  // Loads a registry from YAML:
  //   defaults: {world: 0, sensor: 10, workpiece: 100}
  //   frames:
  //     - {id: 0, name: world, kind: world, position: cartesian_m, orientation: quaternion_xyzw}
  //     - {id: 10, name: bin_camera, kind: sensor, parent: 0,
  //        pose: {position: [0.5, 0, 1.2], orientation: [1, 0, 0, 0]}, ...}
  // The parent pose is always metres + quaternion [x, y, z, w]. Throws FrameError naming the key on any
  // problem: unknown kind/representation, duplicate id, unknown parent, a parent cycle, missing defaults.
  static FrameRegistry FromYamlFile(const std::string& path);
  static FrameRegistry FromYamlString(const std::string& text);

  // Adds or replaces a frame. Throws FrameError if its parent is unknown or would create a cycle.
  void Add(const FrameDefinition& frame);
  void SetDefault(FrameKind kind, FrameId id);  // throws FrameError if id is unknown or of another kind

  bool Contains(FrameId id) const { return frames_.count(id) != 0; }
  // Throws FrameError("unknown FrameId N; registered: ...") when absent.
  const FrameDefinition& Get(FrameId id) const;
  const FrameDefinition* Find(FrameId id) const;  // nullptr when absent
  FrameId DefaultFor(FrameKind kind) const;
  // The FrameId an optional FrameId stands for: the value, or the default of that kind.
  FrameId Resolve(std::optional<FrameId> id, FrameKind kind) const { return id ? *id : DefaultFor(kind); }
  std::vector<FrameId> Ids() const;

  // X_world_frame: the pose of a world or sensor frame in the root world frame, by chaining parents.
  // Throws FrameError for workpiece frames (they have no fixed pose).
  Eigen::Isometry3d WorldFromFrame(FrameId id) const;

  // Wire numbers → SI, in the frame's own coordinates. Throw FrameError on an unknown FrameId or a wrong
  // number of values. Quaternions are normalised (validation rejects far-from-unit ones first).
  Eigen::Vector3d ToVector(FrameId id, const std::vector<double>& position) const;
  Eigen::Quaterniond ToRotation(FrameId id, const std::vector<double>& orientation) const;
  template <FrameKind K>
  Eigen::Vector3d ToVector(const BasicPosition<K>& p) const {
    return ToVector(Resolve(p.frame_id, K), p.position);
  }
  // X_frame_object for a pose expressed in its FrameId.
  template <FrameKind K>
  Eigen::Isometry3d ToIsometry(const BasicPose<K>& pose) const {
    const FrameId id = Resolve(pose.frame_id, K);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = ToRotation(id, pose.orientation).toRotationMatrix();
    X.translation() = ToVector(id, pose.position);
    return X;
  }

  // SI → wire numbers in the representation of FrameId `id`.
  std::vector<double> FromVector(FrameId id, const Eigen::Vector3d& p) const;
  std::vector<double> FromRotation(FrameId id, const Eigen::Quaterniond& q) const;
  template <FrameKind K>
  BasicPose<K> FromIsometry(const Eigen::Isometry3d& X, FrameId id) const {
    BasicPose<K> pose;
    pose.frame_id = id;
    pose.position = FromVector(id, X.translation());
    pose.orientation = FromRotation(id, Eigen::Quaterniond(X.linear()));
    return pose;
  }
  template <FrameKind K>
  BasicPosition<K> FromVectorAs(const Eigen::Vector3d& p, FrameId id) const {
    return BasicPosition<K>{id, FromVector(id, p)};
  }

 private:
  std::map<FrameId, FrameDefinition> frames_;
  std::map<FrameKind, FrameId> defaults_;
};

// Exact conversions between rotations and Euler ZYX angles [yaw, pitch, roll] (rad). At pitch = ±π/2 the
// decomposition is not unique: roll is set to 0 and yaw carries the whole rotation about z.
Eigen::Vector3d EulerZyxFromRotation(const Eigen::Matrix3d& R);
Eigen::Matrix3d RotationFromEulerZyx(const Eigen::Vector3d& yaw_pitch_roll);

// The axis-aligned box, in the root world frame (metres), that holds an Area3D (corners in either order).
// With both corners in one FrameId the area is the box axis-aligned in that frame (spec §2.4.1), so for a
// frame rotated against the world this is the hull of its eight corners; corners in two FrameIds span a box
// axis-aligned in the world. Throws FrameError for an unknown FrameId or a wrong value count.
Eigen::AlignedBox3d AreaWorldBox(const FrameRegistry& frames, const Area3D& area);

}  // namespace hcm::interface
