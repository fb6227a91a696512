// Scene: containers, part types, the drop rule and the deterministic bin filling.
#include "hcm/hw_sim/scene.hpp"

#include <gtest/gtest.h>

#include "hcm/geometry/primitives.hpp"

namespace hcm::hw_sim {
namespace {

Scene MakeScene() {
  Scene scene;
  scene.AddSolid(
      Solid::Box("table", Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.025)), {2.0, 2.0, 0.05}, "table"));
  Container bin;
  bin.name = "bin";
  bin.role = "bin";
  bin.X_WC = Eigen::Translation3d(0.5, 0.0, 0.0);
  bin.outer_size = {0.4, 0.3, 0.15};
  bin.wall = 0.01;
  bin.floor = 0.01;
  scene.AddContainer(bin);
  scene.AddPartType(PartType::FromMesh(1, "box", geometry::MakeBox({0.06, 0.04, 0.025}), 0.1));
  scene.AddPartType(PartType::FromMesh(2, "pin", geometry::MakePin(0.008, 0.07, 0.001), 0.03));
  return scene;
}

bool Overlap(const geometry::Aabb& a, const geometry::Aabb& b, double tol) {
  return ((a.min.array() + tol) < b.max.array()).all() && ((b.min.array() + tol) < a.max.array()).all();
}

TEST(Scene, ContainerIsFloorAndFourWalls) {
  Scene scene = MakeScene();
  EXPECT_EQ(scene.solids().size(), 6u);
  const geometry::Aabb in = scene.FindContainer("bin")->InteriorInWorld();
  EXPECT_NEAR(in.min.x(), 0.31, 1e-12);
  EXPECT_NEAR(in.max.y(), 0.14, 1e-12);
  EXPECT_NEAR(in.min.z(), 0.01, 1e-12);
  Container bad;
  bad.name = "thin";
  bad.outer_size = {0.02, 0.3, 0.1};
  bad.wall = 0.01;
  EXPECT_THROW(scene.AddContainer(bad), std::invalid_argument);
}

TEST(Scene, DroppedPartRestsOnTheHighestSupport) {
  Scene scene = MakeScene();
  const int a = scene.AddPart(1, Eigen::Isometry3d(Eigen::Translation3d(-0.3, 0.0, 0.5)));
  ASSERT_TRUE(scene.DropPart(a));
  EXPECT_NEAR(scene.PartWorldAabb(*scene.FindPart(a)).min.z(), 0.0, 1e-12);  // on the table
  const int b = scene.AddPart(1, Eigen::Isometry3d(Eigen::Translation3d(-0.29, 0.01, 0.5)));
  scene.DropPart(b);
  EXPECT_NEAR(scene.PartWorldAabb(*scene.FindPart(b)).min.z(), 0.025, 1e-12);  // on the first part
  const int c = scene.AddPart(1, Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.0, 0.5)));
  scene.DropPart(c);
  EXPECT_NEAR(scene.PartWorldAabb(*scene.FindPart(c)).min.z(), 0.01, 1e-12);  // on the bin floor
  EXPECT_TRUE(scene.RemovePart(b));
  EXPECT_FALSE(scene.RemovePart(b));
  EXPECT_THROW(scene.AddPart(99, Eigen::Isometry3d::Identity()), std::invalid_argument);
}

TEST(Scene, FillContainerIsInsideNonOverlappingAndDeterministic) {
  Scene scene = MakeScene();
  std::vector<int> ids = scene.FillContainer("bin", 1, 6, 42);
  const std::vector<int> pins = scene.FillContainer("bin", 2, 6, 43);
  ids.insert(ids.end(), pins.begin(), pins.end());
  ASSERT_EQ(ids.size(), 12u);
  const geometry::Aabb in = scene.FindContainer("bin")->InteriorInWorld();
  std::vector<geometry::Aabb> boxes;
  for (int id : ids) boxes.push_back(scene.PartWorldAabb(*scene.FindPart(id)));
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    EXPECT_TRUE((boxes[i].min.array() >= in.min.array() - 1e-9).all()) << i;
    EXPECT_TRUE((boxes[i].max.head<2>().array() <= in.max.head<2>().array() + 1e-9).all()) << i;
    // Flattest orientation: the pin lies down.
    EXPECT_LT(boxes[i].Size().z(), 0.0251) << i;
    for (std::size_t j = i + 1; j < boxes.size(); ++j)
      EXPECT_FALSE(Overlap(boxes[i], boxes[j], 1e-9)) << i << " " << j;
  }
  Scene again = MakeScene();
  again.FillContainer("bin", 1, 6, 42);
  again.FillContainer("bin", 2, 6, 43);
  for (std::size_t i = 0; i < 12; ++i)
    EXPECT_TRUE(again.parts()[i].X_WP.isApprox(scene.parts()[i].X_WP, 0.0)) << i;
  Scene other = MakeScene();
  other.FillContainer("bin", 1, 6, 7);
  EXPECT_FALSE(other.parts()[0].X_WP.isApprox(scene.parts()[0].X_WP, 1e-6));
  EXPECT_THROW(scene.FillContainer("nope", 1, 1, 0), std::invalid_argument);
}

}  // namespace
}  // namespace hcm::hw_sim
