#include "hcm/robot/collision.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>

#include "hcm/robot/kinematics.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::robot {
namespace {

const std::string kMbm = std::string(HCM_SOURCE_DIR) + "/datasets/benchmarks/mbm/";
const std::string kRobots = std::string(HCM_SOURCE_DIR) + "/datasets/robots/";

RobotModel LoadMbm(const std::string& file) {
  LoadOptions options;
  options.allow_zero_mass_links = true;
  return RobotModel::FromUrdfFile(kMbm + file, options);
}

int CountOccurrences(const std::string& path, const std::string& needle) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  int count = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++count;
  return count;
}

TEST(Collision, MbmSpherizedModelsLoadWithTheirSphereCounts) {
  const RobotModel panda = LoadMbm("panda/panda_spherized.urdf");
  EXPECT_EQ(TotalSphereCount(panda), 59);  // incl. the hand and fingers
  const RobotModel ur5 = LoadMbm("ur5/ur5_spherized.urdf");
  EXPECT_EQ(TotalSphereCount(ur5), 40);
  // Spheres stay in their own link frames, welded links included.
  const LinkFrame& hand = panda.links()[panda.FindLink("panda_hand")];
  EXPECT_EQ(hand.body, 6);
  EXPECT_FALSE(hand.spheres.empty());
}

TEST(Collision, SrdfPairsAndAdjacency) {
  const RobotModel panda = LoadMbm("panda/panda_spherized.urdf");
  const std::string srdf = kMbm + "panda/panda.srdf";
  const std::vector<LinkPair> from_srdf = ReadSrdfDisabledPairs(srdf, panda);
  EXPECT_GT(from_srdf.size(), 10u);
  EXPECT_LE(static_cast<int>(from_srdf.size()), CountOccurrences(srdf, "<disable_collisions"));
  EXPECT_TRUE(std::binary_search(from_srdf.begin(), from_srdf.end(), LinkPair{"panda_link0", "panda_link1"}));
  const std::vector<LinkPair> disabled = DisabledCollisionPairs(panda, SelfCollisionOptions{}, from_srdf);
  EXPECT_TRUE(std::is_sorted(disabled.begin(), disabled.end()));
  // Welded: the hand and its fingers are one body.
  EXPECT_TRUE(
      std::binary_search(disabled.begin(), disabled.end(), LinkPair{"panda_hand", "panda_leftfinger"}));
  const auto pairs = SelfCollisionCheckPairs(panda, disabled);
  EXPECT_FALSE(pairs.empty());
  for (const auto& [i, j] : pairs) {
    const LinkPair named = std::minmax(panda.links()[i].name, panda.links()[j].name);
    EXPECT_FALSE(std::binary_search(disabled.begin(), disabled.end(), named));
    EXPECT_GT(std::abs(panda.links()[i].body - panda.links()[j].body), 1);
  }
  // The hand is still checked against the base.
  const int base = panda.FindLink("panda_link0"), hand = panda.FindLink("panda_hand");
  EXPECT_NE(std::find(pairs.begin(), pairs.end(), std::make_pair(std::min(base, hand), std::max(base, hand))),
            pairs.end());
  try {
    ReadSrdfDisabledPairs(kMbm + "panda/missing.srdf", panda);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("SRDF '" + kMbm + "panda/missing.srdf'"), std::string::npos);
  }
}

TEST(Collision, UrSelfCollisionSkipsPairsOneJointApart) {
  const RobotModel ur5 = LoadMbm("ur5/ur5_spherized.urdf");
  const std::vector<LinkPair> disabled =
      DisabledCollisionPairs(ur5, SelfCollisionOptions{}, ReadSrdfDisabledPairs(kMbm + "ur5/ur5.srdf", ur5));
  // lessons.md: wrist_2_link and fts_robotside spheres always touch; they are one joint apart.
  EXPECT_TRUE(
      std::binary_search(disabled.begin(), disabled.end(), LinkPair{"fts_robotside", "wrist_2_link"}));
}

// Sample points inside each primitive; every one must lie in some generated sphere.
TEST(Collision, GeneratedSpheresCoverPrimitives) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CollisionShape box;
  box.type = ShapeType::kBox;
  box.box_size = Eigen::Vector3d(0.3, 0.1, 0.05);
  box.X_link_shape = Eigen::Translation3d(0.1, 0, 0) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY());
  CollisionShape cylinder;
  cylinder.type = ShapeType::kCylinder;
  cylinder.radius = 0.04;
  cylinder.length = 0.25;
  CollisionShape capsule = cylinder;
  capsule.type = ShapeType::kCapsule;
  for (const CollisionShape& shape : {box, cylinder, capsule}) {
    const std::vector<Sphere> spheres = SpheresCovering(shape);
    ASSERT_FALSE(spheres.empty());
    for (int k = 0; k < 2000; ++k) {
      Eigen::Vector3d local;
      if (shape.type == ShapeType::kBox) {
        local = 0.5 * shape.box_size.cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
      } else {
        Eigen::Vector2d xy(u(rng), u(rng));
        if (xy.norm() > 1.0) continue;
        local << shape.radius * xy, 0.5 * shape.length * u(rng);
      }
      const Eigen::Vector3d p = shape.X_link_shape * local;
      bool covered = false;
      for (const Sphere& s : spheres) covered = covered || (p - s.centre_in_link).norm() <= s.radius + 1e-12;
      EXPECT_TRUE(covered) << p.transpose();
    }
  }
  CollisionShape mesh;  // a mesh element whose file was never read: no silent empty cover
  mesh.type = ShapeType::kMesh;
  mesh.mesh_filename = "a.stl";
  EXPECT_THROW(SpheresCovering(mesh), std::invalid_argument);
}

TEST(Collision, AllLinkSpheresInWorldAfterFk) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda_jaw.urdf");
  RobotData data(model);
  ForwardKinematics(model, data, Eigen::VectorXd::Zero(7));
  UpdateLinkPoses(model, data);
  const int gripper = model.FindLink("jaw_gripper");
  ASSERT_GE(gripper, 0);
  ASSERT_FALSE(model.links()[gripper].spheres.empty());
  const Eigen::Vector3d centre = data.X_base_link[gripper] * model.links()[gripper].spheres[0].centre_in_link;
  EXPECT_GT(centre.z(), 0.5);  // the gripper hangs below the flange, ~0.9 m up at q = 0
}

}  // namespace
}  // namespace hcm::robot
