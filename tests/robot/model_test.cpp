#include "hcm/robot/model.hpp"

#include <gtest/gtest.h>

#include <string>

#include "hcm/robot/collision.hpp"

namespace hcm::robot {
namespace {

const std::string kData = std::string(HCM_SOURCE_DIR) + "/tests/data/robot/";
const std::string kRobots = std::string(HCM_SOURCE_DIR) + "/datasets/robots/";

// Loads `file` expecting failure; returns the error for inspection.
RobotModelError LoadError(const std::string& path) {
  try {
    RobotModel::FromUrdfFile(path);
  } catch (const RobotModelError& e) {
    return e;
  }
  ADD_FAILURE() << path << " loaded but should have been rejected";
  return RobotModelError(ModelErrorCode::kParseError, "");
}

struct BadCase {
  const char* file;
  ModelErrorCode code;
  const char* message;  // expected substring
};

class MalformedUrdf : public ::testing::TestWithParam<BadCase> {};

TEST_P(MalformedUrdf, RejectedWithSpecificMessage) {
  const BadCase& c = GetParam();
  const RobotModelError e = LoadError(kData + c.file);
  EXPECT_EQ(e.code(), c.code) << e.what();
  EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find(c.file), std::string::npos) << "message names the file: " << e.what();
}

INSTANTIATE_TEST_SUITE_P(
    AllFiles, MalformedUrdf,
    ::testing::Values(
        BadCase{"kinematic_loop.urdf", ModelErrorCode::kKinematicLoop,
                "kinematic loop: link 'b' is the child of both joint 'j2' and joint 'j3'"},
        BadCase{"no_root_cycle.urdf", ModelErrorCode::kKinematicLoop,
                "every link has a parent joint, so there is no root"},
        BadCase{"planar_joint.urdf", ModelErrorCode::kUnknownJointType,
                "joint 'slide_plane' is planar, which is not supported on the chain"},
        BadCase{"unknown_joint_type.urdf", ModelErrorCode::kUnknownJointType,
                "joint 'weird' has unknown type 'spherical'"},
        BadCase{"zero_mass.urdf", ModelErrorCode::kNonPhysicalInertial,
                "link 'a': non-physical inertial: mass must be > 0 kg (got 0) (set "
                "LoadOptions::allow_zero_mass_links"},
        BadCase{"negative_mass.urdf", ModelErrorCode::kNonPhysicalInertial,
                "link 'a': non-physical inertial: mass must be > 0 kg (got -2)"},
        BadCase{"triangle_violation.urdf", ModelErrorCode::kNonPhysicalInertial,
                "link 'a': non-physical inertial: principal moments 0.01, 0.01, 0.05 kg m^2 violate the "
                "triangle inequality"},
        BadCase{"not_positive_definite.urdf", ModelErrorCode::kNonPhysicalInertial,
                "link 'a': non-physical inertial: inertia tensor is not positive definite"},
        BadCase{"missing_inertial.urdf", ModelErrorCode::kMissingInertial,
                "joint 'j1' moves no mass: link 'a' and the links welded to it have no <inertial>"},
        BadCase{"unknown_link.urdf", ModelErrorCode::kParseError, "joint 'j1' names unknown link 'ghost'"},
        BadCase{"not_xml.urdf", ModelErrorCode::kParseError, "not well-formed XML"},
        BadCase{"no_limit.urdf", ModelErrorCode::kParseError, "urdfdom could not parse"}));

TEST(RobotModel, MissingFileNamesThePath) {
  const RobotModelError e = LoadError(kData + "does_not_exist.urdf");
  EXPECT_EQ(e.code(), ModelErrorCode::kFileNotFound);
  EXPECT_EQ(std::string(e.what()), "robot model: URDF file '" + kData + "does_not_exist.urdf' not found");
}

TEST(RobotModel, UnknownTipLink) {
  LoadOptions options;
  options.tip_link = "nope";
  try {
    RobotModel::FromUrdfFile(kRobots + "panda.urdf", options);
    FAIL();
  } catch (const RobotModelError& e) {
    EXPECT_EQ(e.code(), ModelErrorCode::kUnknownLink);
    EXPECT_NE(std::string(e.what()).find("tip link 'nope' is not a link of the URDF"), std::string::npos);
  }
}

TEST(RobotModel, PandaLimitsFromUrdfAndYaml) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda.urdf");
  ASSERT_EQ(model.dof(), 7);
  EXPECT_EQ(model.tip_link(), "panda_link8");
  EXPECT_EQ(model.root_link(), "panda_link0");
  const Joint& j4 = model.joints()[3];
  EXPECT_EQ(j4.name, "panda_joint4");
  EXPECT_DOUBLE_EQ(j4.limits.position_min, -3.0718);
  EXPECT_DOUBLE_EQ(j4.limits.position_max, -0.0698);
  EXPECT_DOUBLE_EQ(j4.limits.velocity, 2.175);
  EXPECT_DOUBLE_EQ(j4.limits.effort, 87.0);
  EXPECT_DOUBLE_EQ(j4.limits.acceleration, 12.5);
  EXPECT_DOUBLE_EQ(j4.limits.jerk, 6250.0);
  EXPECT_DOUBLE_EQ(j4.limits.effort_rate, 1000.0);
  EXPECT_DOUBLE_EQ(j4.armature, 0.1);
  EXPECT_DOUBLE_EQ(j4.friction.phi1, 1.2794);
  EXPECT_NEAR(j4.friction.Torque(0.0), 0.0, 1e-15);
  // phi1 (1/(1+exp(-phi2 (1+phi3))) - 1/(1+exp(-phi2 phi3))) for joint 4 at 1 rad/s.
  EXPECT_NEAR(j4.friction.Torque(1.0), 0.5713, 1e-3);
  EXPECT_DOUBLE_EQ(model.joints()[6].limits.effort, 12.0);
  // Gaz link-7 mass, in the link frame.
  EXPECT_NEAR(model.BodyInertiaInLinkFrame(6).mass, 0.735522, 1e-12);
  EXPECT_NEAR(model.BodyInertiaInLinkFrame(6).com.z(), 6.1597e-2, 1e-12);
}

TEST(RobotModel, ToolVariantsMergeGripperIntoLastBody) {
  const RobotModel bare = RobotModel::FromUrdfFile(kRobots + "ur5e.urdf");
  const RobotModel vacuum = RobotModel::FromUrdfFile(kRobots + "ur5e_vacuum.urdf");
  const RobotModel jaw = RobotModel::FromUrdfFile(kRobots + "ur5e_jaw.urdf");
  EXPECT_EQ(vacuum.tip_link(), "tcp");
  EXPECT_EQ(jaw.tip_link(), "tcp");
  EXPECT_EQ(vacuum.dof(), 6);
  EXPECT_NEAR(vacuum.bodies().back().inertia.mass - bare.bodies().back().inertia.mass, 0.35, 1e-12);
  EXPECT_NEAR(jaw.bodies().back().inertia.mass - bare.bodies().back().inertia.mass, 0.9, 1e-12);
  const int gripper = jaw.FindLink("jaw_gripper");
  ASSERT_GE(gripper, 0);
  EXPECT_EQ(jaw.links()[gripper].body, 5);
  EXPECT_EQ(jaw.links()[gripper].collision.size(), 3u);
}

TEST(RobotModel, AllShippedDescriptionsLoadWithPhysicalBodies) {
  for (const char* robot : {"ur5e", "panda", "scara"}) {
    for (const char* variant : {"", "_vacuum", "_jaw"}) {
      const std::string file = kRobots + robot + variant + ".urdf";
      SCOPED_TRACE(file);
      const RobotModel model = RobotModel::FromUrdfFile(file);
      EXPECT_EQ(model.dof(), std::string(robot) == "panda" ? 7 : std::string(robot) == "ur5e" ? 6 : 4);
      for (const Body& body : model.bodies()) {
        std::string why;
        EXPECT_TRUE(body.inertia.IsPhysical(&why)) << why;
      }
      for (const Joint& joint : model.joints()) {
        EXPECT_LT(joint.limits.acceleration, kNoLimit) << joint.name;
        EXPECT_LT(joint.limits.jerk, kNoLimit) << joint.name;
        EXPECT_LT(joint.limits.effort, kNoLimit) << joint.name;
      }
      EXPECT_GT(TotalSphereCount(model), 0);
    }
  }
}

TEST(RobotModel, PrimitivesAndCapsulesAreRead) {
  LoadOptions options;
  options.package_path = {kData};  // package://x/ is tests/data/robot/x/
  options.use_package_path_environment = false;
  const RobotModel model = RobotModel::FromUrdfFile(kData + "primitives.urdf", options);
  ASSERT_EQ(model.dof(), 1);
  EXPECT_EQ(model.joints()[0].type, JointType::kContinuous);
  EXPECT_EQ(model.joints()[0].limits.position_min, -kNoLimit);
  const LinkFrame& a = model.links()[model.FindLink("a")];
  ASSERT_EQ(a.collision.size(), 4u);
  EXPECT_EQ(a.collision[0].type, ShapeType::kSphere);
  EXPECT_EQ(a.collision[1].type, ShapeType::kCylinder);
  EXPECT_EQ(a.collision[2].type, ShapeType::kCapsule);
  EXPECT_DOUBLE_EQ(a.collision[2].length, 0.12);
  EXPECT_EQ(a.collision[3].type, ShapeType::kMesh);
  EXPECT_EQ(a.collision[3].mesh_filename, "package://x/meshes/a.stl");
  EXPECT_DOUBLE_EQ(a.collision[3].mesh_scale.x(), 0.001);
  EXPECT_EQ(a.collision[3].mesh_path, kData + "x/meshes/a.stl");
  ASSERT_TRUE(a.collision[3].mesh);
  EXPECT_NEAR(a.collision[3].mesh->Volume(), 0.010 * 0.020 * 0.030, 1e-12);  // a 10 x 20 x 30 mm box
  EXPECT_GT(a.collision[3].mesh_cover.spheres, 0);
  const LinkFrame& base = model.links()[model.FindLink("base")];
  EXPECT_EQ(base.body, -1);
  EXPECT_EQ(base.collision[0].type, ShapeType::kBox);
}

TEST(RobotModel, InertiaValidationMessages) {
  Inertia inertia{1.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.01, 0.01, 0.05).asDiagonal()};
  std::string why;
  EXPECT_FALSE(inertia.IsPhysical(&why));
  EXPECT_NE(why.find("triangle inequality"), std::string::npos) << why;
  inertia.inertia_about_com = Eigen::Vector3d(0.01, 0.02, 0.025).asDiagonal();
  EXPECT_TRUE(inertia.IsPhysical(&why));
  Payload payload{-1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()};
  EXPECT_FALSE(payload.IsValid(&why));
  EXPECT_EQ(why, "payload mass must be >= 0 kg");
}

TEST(RobotModel, CopiesForSimulation) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda.urdf");
  const RobotModel heavy = model.WithScaledInertials(1.2);
  for (int i = 0; i < model.dof(); ++i) {
    EXPECT_NEAR(heavy.bodies()[i].inertia.mass, 1.2 * model.bodies()[i].inertia.mass, 1e-12);
  }
  Payload payload{1.5, Eigen::Vector3d(0, 0, 0.05), Eigen::Vector3d(0.002, 0.002, 0.001).asDiagonal()};
  const RobotModel loaded = model.WithPayload(payload);
  EXPECT_NEAR(loaded.bodies().back().inertia.mass, model.bodies().back().inertia.mass + 1.5, 1e-12);
  EXPECT_THROW(model.WithScaledInertials(0.0), std::invalid_argument);
  try {
    model.WithBodyInertia(2, Inertia{});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("body of joint 'panda_joint3': mass must be > 0 kg"),
              std::string::npos)
        << e.what();
  }
}

TEST(RobotModel, BadLimitsYamlIsRejected) {
  LoadOptions options;
  options.limits_yaml = kData + "unknown_joint.limits.yaml";
  try {
    RobotModel::FromUrdfFile(kRobots + "panda.urdf", options);
    FAIL();
  } catch (const RobotModelError& e) {
    EXPECT_EQ(e.code(), ModelErrorCode::kInvalidLimits);
    EXPECT_NE(std::string(e.what()).find("joint 'panda_joint9' is not a movable joint of the chain"),
              std::string::npos)
        << e.what();
  }
}

// Extra spheres (a held part) go onto one link after its own; bad input is refused with the reason.
TEST(RobotModel, WithLinkSpheresAppendsToOneLink) {
  const RobotModel model =
      RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) + "/datasets/robots/ur5e_vacuum.urdf");
  const int tip = model.tip_link_index();
  const RobotModel held = model.WithLinkSpheres(tip, {{Eigen::Vector3d(0, 0, 0.05), 0.03}});
  ASSERT_EQ(held.links()[tip].spheres.size(), model.links()[tip].spheres.size() + 1);
  EXPECT_EQ(held.links()[tip].spheres.back().radius, 0.03);
  for (size_t l = 0; l < model.links().size(); ++l)
    if (static_cast<int>(l) != tip) {
      EXPECT_EQ(held.links()[l].spheres.size(), model.links()[l].spheres.size());
    }
  try {
    model.WithLinkSpheres(99, {});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("WithLinkSpheres: link index 99 is not one of the", 0), 0u)
        << e.what();
  }
  try {
    model.WithLinkSpheres(tip, {{Eigen::Vector3d::Zero(), 0.0}});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "WithLinkSpheres: every sphere needs a finite centre and a radius > 0");
  }
}

}  // namespace
}  // namespace hcm::robot
