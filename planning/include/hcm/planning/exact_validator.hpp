// ExactValidator: dense validation of a trajectory against the exact geometry with FCL (the planner's sphere
// model is an approximation; this checks the real shapes).
//
// Geometry:
//  * World: every primitive of the CollisionWorld (box, cylinder, sphere) as the FCL shape of the same
//    dimensions, except the bounding-box proxies of mesh obstacles (Primitive::mesh >= 0), which are replaced
//    by the mesh itself (an FCL BVH of OBBRSS over its triangles). All in one DynamicAABBTree broadphase.
//  * Robot: each link's URDF <collision> elements (robot::LinkFrame::collision: spheres, boxes, cylinders,
//    capsules) placed by forward kinematics; a link without primitive collision elements (a spherized URDF
//    whose collision elements the model turned into spheres, or a mesh collision element) contributes its
//    collision spheres instead (robot::LinkFrame::spheres), as the only geometry the model knows.
//    Robot shapes sit in their own DynamicAABBTree broadphase, refitted at every sample.
//
// What "valid" means at a sample:
//  * robot–world: the FCL distance between every robot shape and every obstacle is >= world_margin (m).
//    Each candidate pair from the broadphase is first tested with FCL's boolean collide (a contact fails at
//    once and its distance counts as 0); only pairs that do not touch get an unsigned fcl::distance (GJK,
//    libccd). No signed-distance query is ever made: Debian's FCL 0.7 is built with assertions and aborted
//    the process on penetrating mesh–primitive signed-distance queries (shared/reference/lessons.md).
//  * self: the checked link pairs (robot::SelfCollisionCheckPairs with the given disabled pairs) do not touch
//    (boolean collide; distance >= 0, the same rule as the planner's self pairs).
//
// Density: every sample at rate_hz over [0, duration] plus the final instant is covered, either computed or
// certified. At a computed sample FCL gives the robot–world clearance d_w and the minimum distance d_s over
// the checked self pairs (both capped at report_distance). Between computed samples no point of the robot
// moves farther than m = sum_k R_k |q_k(t_j) - q_k(t_{j-1})| summed over the samples since then, where R_k
// bounds the distance of any robot shape point outboard of joint k from that joint's axis (from the
// model's constant link offsets, shape bounding spheres and prismatic ranges; configuration independent;
// R_k = 1 for a prismatic joint). So a later sample keeps world clearance >= d_w - m and self distance >=
// d_s - 2 m; while d_w - m >= world_margin and d_s - 2 m > 0 it is certified without a query, otherwise it
// is computed. `min_world_clearance` is the minimum over the computed samples (certified ones are >= the
// margin by construction, and near the minimum the samples are computed since the bound runs out).
// Frames: everything in the robot model's base frame W (the CollisionWorld's frame). Units: m, rad, s.
// FCL and its headers stay inside the implementation (pimpl). Not thread-safe: one validator per thread.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/collision_world.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::planning {

struct ExactValidationOptions {
  double rate_hz = 1000.0;      // samples per second (> 0)
  double world_margin = 0.005;  // m, required robot–world distance (>= 0)
  bool self_collision = true;   // check the self pairs (contact only)
  double report_distance =
      0.05;  // m, clearances are computed up to this (> world_margin); beyond: "at least"
  bool certify_by_motion_bound = true;  // false: compute every sample's distances (slower; same verdict)
  bool IsValid(std::string* why) const;

  // What the MotionPlanner runs after its sphere-model validation passed at every 1 kHz sample:
  // robot–world distance >= margin; self pairs off, because that validation already kept every checked
  // self pair of spheres apart and the spheres contain the exact shapes (robot::SpheresCovering is a
  // conservative cover, and a link without primitives is its spheres), so an exact self contact is
  // impossible there (measured: the exact self-distance queries doubled the cost, hcm-bench-planning_world).
  static ExactValidationOptions AfterSphereValidation(double margin);
};

enum class ExactStatus {
  kValid,             // every sample keeps the world margin and no checked self pair touches
  kWorldContact,      // a robot shape touches or penetrates an obstacle (FCL boolean collide)
  kWorldBelowMargin,  // a robot shape is nearer to an obstacle than world_margin, without touching it
  kSelfContact,       // two checked robot links touch
};
const char* ToString(ExactStatus status);

struct ExactValidationReport {
  ExactStatus status = ExactStatus::kValid;
  bool valid() const { return status == ExactStatus::kValid; }
  std::string message;            // empty when valid; else what failed first, when, which link and obstacle
  int samples = 0;                // samples covered (computed or certified)
  int computed_samples = 0;       // samples whose robot–world distances were computed with FCL
  double first_violation_s = -1;  // time of the first failing sample, -1 if none
  // m, minimum exact robot–world distance over the computed samples, capped at report_distance (0 when a
  // contact was found; +report_distance for an empty world).
  double min_world_clearance = 0.0;
  double min_clearance_time_s = 0.0;  // when it occurred
  std::string nearest_link;           // robot link and obstacle name of that minimum
  std::string nearest_obstacle;
};

// The exact state query (one configuration).
struct ExactStateReport {
  ExactStatus status = ExactStatus::kValid;
  double world_clearance = 0.0;  // m, capped at the report distance; 0 on contact
  std::string link, obstacle;    // nearest (or touching) pair; for kSelfContact the two links
};

class ExactValidator {
 public:
  // Throws std::invalid_argument when the model has no collision geometry at all.
  ExactValidator(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled_pairs);
  ~ExactValidator();
  ExactValidator(const ExactValidator&) = delete;
  ExactValidator& operator=(const ExactValidator&) = delete;

  // Rebuilds the FCL world (meshes are shared, their BVHs cached per mesh object).
  void SetWorld(const CollisionWorld& world);
  int num_robot_shapes() const;
  int num_world_objects() const;
  // R_k of the motion bound above (m per rad, or per m for prismatic joints), one per joint.
  const Eigen::VectorXd& joint_reach() const;

  ExactStateReport CheckState(const Eigen::Ref<const Eigen::VectorXd>& q, double world_margin,
                              bool self_collision = true, double report_distance = 0.05) const;
  ExactValidationReport Validate(const Trajectory& trajectory, const ExactValidationOptions& options) const;

  // Exact FCL distance (unsigned; 0 when touching) between a sphere (centre in W, radius) and the FCL object
  // built for primitives()[primitive_index] of the last world (its mesh for a mesh proxy): for tests against
  // the analytic SignedDistance. Throws std::out_of_range for a bad index.
  double SphereDistance(const Eigen::Vector3d& centre_W, double radius, int primitive_index) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::planning
