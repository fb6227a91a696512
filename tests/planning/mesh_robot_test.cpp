// A robot whose links carry only mesh collision geometry (tests/data/robot/hcm_mesh_arm: the UR5e + vacuum
// tool with every collision primitive replaced by an STL/OBJ/DAE mesh) plans around a bin's walls: the
// straight joint-space line from a pick pose in the bin to a pose beside it sweeps mesh links through a wall
// (the exact validator, on the meshes themselves, says so, and so does the sphere checker on the covers), and
// the planner's trajectory clears the walls, validated on the sphere covers and then on the exact meshes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "hcm/planning/exact_validator.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/planning/validation.hpp"
#include "hcm/robot/ik.hpp"

namespace hcm::planning {
namespace {

namespace fs = std::filesystem;

robot::RobotModel MeshArm() {
  robot::LoadOptions options;
  options.package_path = {(fs::path(HCM_SOURCE_DIR) / "tests/data/robot").string()};
  options.use_package_path_environment = false;
  return robot::RobotModel::FromUrdfFile(
      (fs::path(HCM_SOURCE_DIR) / "tests/data/robot/hcm_mesh_arm/mesh_arm.urdf").string(), options);
}

// The default cell's bin (outer 0.4 x 0.3 x 0.15 m, 1 cm walls and floor) at x = 0.5 m in the base frame.
CollisionWorld BinWorld() {
  CollisionWorld world;
  const Eigen::Vector3d c(0.5, 0.0, 0.0);
  auto box = [&](const std::string& name, const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
    world.Add(Primitive::Box(name, Eigen::Isometry3d(Eigen::Translation3d(c + centre)), size));
  };
  box("bin/floor", {0, 0, 0.005}, {0.4, 0.3, 0.01});
  box("bin/wall-x", {-0.195, 0, 0.075}, {0.01, 0.3, 0.15});
  box("bin/wall+x", {0.195, 0, 0.075}, {0.01, 0.3, 0.15});
  box("bin/wall-y", {0, -0.145, 0.075}, {0.4, 0.01, 0.15});
  box("bin/wall+y", {0, 0.145, 0.075}, {0.4, 0.01, 0.15});
  return world;
}

// The IK solution nearest the default cell's start configuration for the tool pointing down at p.
Eigen::VectorXd ToolDownAt(const robot::RobotModel& model, const Eigen::Vector3d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X.translation() = p;
  const robot::IkResult ik = robot::UrAnalyticIk(model).Solve(X);
  EXPECT_TRUE(ik.ok()) << ik.message;
  Eigen::VectorXd reference(6);
  reference << 0.0, -1.4, 1.6, -1.77, -1.5708, 0.0;
  const auto q = robot::ChooseSolution(model, ik.solutions, reference);
  EXPECT_TRUE(q.has_value());
  return q.value_or(reference);
}

TEST(MeshRobot, PlansAroundTheBinWallsWithOnlyMeshCollisionGeometry) {
  const robot::RobotModel model = MeshArm();
  for (const robot::LinkFrame& link : model.links())
    for (const robot::CollisionShape& shape : link.collision) ASSERT_EQ(shape.type, robot::ShapeType::kMesh);
  const std::vector<robot::LinkPair> disabled = robot::DisabledCollisionPairs(model, {});
  const Eigen::VectorXd start = ToolDownAt(model, {0.5, 0.0, 0.06});  // in the bin
  const Eigen::VectorXd goal = ToolDownAt(model, {0.5, 0.30, 0.06});  // beside it, beyond the +y wall
  const CollisionWorld world = BinWorld();
  const KinematicLimits limits =
      LimitsFromModel(model, Eigen::VectorXd::Constant(6, 6.0), Eigen::VectorXd::Constant(6, 60.0));

  // The straight line drives the tool into a wall: with the exact meshes ...
  ExactValidator exact(model, disabled);
  EXPECT_EQ(exact.num_robot_shapes(), 9);  // the nine meshes, no stand-in spheres
  exact.SetWorld(world);
  const PolylineTrajectory line({start, goal}, limits);
  ExactValidationOptions contact_only;
  contact_only.self_collision = false;
  contact_only.world_margin = 0.0;
  const ExactValidationReport straight = exact.Validate(line, contact_only);
  EXPECT_EQ(straight.status, ExactStatus::kWorldContact) << straight.message;
  EXPECT_NE(straight.message.find("touches obstacle 'bin/wall"), std::string::npos) << straight.message;
  EXPECT_TRUE(exact.CheckState(start, 0.0, false).status == ExactStatus::kValid);
  EXPECT_TRUE(exact.CheckState(goal, 0.0, false).status == ExactStatus::kValid);
  // ... and with their sphere covers.
  SphereChecker spheres(model, disabled);
  spheres.SetWorld(world);
  EXPECT_FALSE(ValidateTrajectory(line, spheres, limits, model.PositionMin(), model.PositionMax()).valid);

  // The planner goes over the wall; its trajectory passed the sphere validation and the exact one.
  MotionPlanner planner(model, disabled, limits);
  planner.SetWorld(world);
  const PlanOutcome plan = planner.Plan(start, goal, PlanMethod::kHcm, 10.0);
  ASSERT_TRUE(plan.ok()) << ToString(plan.status) << ": " << plan.message;
  EXPECT_GE(plan.exact_min_clearance, plan.clearance_margin - 1e-9);
  ExactValidationOptions options;
  options.self_collision = false;
  const ExactValidationReport report = exact.Validate(*plan.trajectory, options);
  EXPECT_TRUE(report.valid()) << report.message;
  EXPECT_GE(report.min_world_clearance, plan.clearance_margin - 1e-9);
  std::cout << "mesh arm over the bin wall: " << plan.method << ", " << plan.trajectory->duration()
            << " s, exact clearance " << report.min_world_clearance * 1e3 << " mm (link '"
            << report.nearest_link << "', '" << report.nearest_obstacle << "'), planned in "
            << plan.total_seconds << " s\n";
}

}  // namespace
}  // namespace hcm::planning
