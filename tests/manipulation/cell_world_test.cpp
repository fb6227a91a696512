// CellWorld (manipulation/src/cell_world.hpp): the function's model of its cell — WS points and presence
// areas become sensed boxes in the base frame, the carried part's payload is the uniform box of its bounding
// box, and the path watch turns blocked for a sensed obstacle on the samples not yet passed.
#include "../../manipulation/src/cell_world.hpp"

#include <gtest/gtest.h>

#include "hcm/hw_sim/sim_clock.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {
namespace {

class CellWorldTest : public testing::Test {
 protected:
  CellWorldTest()
      : model_(robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) +
                                               "/datasets/robots/ur5e_vacuum.urdf")),
        disabled_(robot::DisabledCollisionPairs(model_, {})),
        frames_(hi::FrameRegistry::Default()) {
    X_W_base_.translation() = Eigen::Vector3d(0.0, 0.0, 0.5);
  }
  CellWorld MakeWorld() {
    return CellWorld(model_, disabled_, planning::CollisionWorld{}, X_W_base_, frames_, clock_,
                     CellWorld::Options{});
  }
  static hi::WsRecognitionResult Point(double x, double y, double z, std::optional<hi::FrameId> frame = {}) {
    hi::WsRecognitionResult r;
    r.items.push_back(hi::PointInfo{hi::SensorPosition{frame, {x, y, z}}});
    return r;
  }
  // The TCP of the arm at q, in the world frame.
  Eigen::Vector3d TcpInWorld(const Eigen::VectorXd& q) {
    robot::RobotData d(model_);
    robot::ForwardKinematics(model_, d, q);
    return X_W_base_ * d.X_base_tcp.translation();
  }

  robot::RobotModel model_;
  std::vector<robot::LinkPair> disabled_;
  hi::FrameRegistry frames_;
  hw_sim::SimClock clock_{10.0};
  Eigen::Isometry3d X_W_base_ = Eigen::Isometry3d::Identity();
};

TEST_F(CellWorldTest, WsPointsBecomeSensedBoxesInTheBaseFrameAndExpire) {
  CellWorld world = MakeWorld();
  EXPECT_TRUE(world.Sensed().primitives().empty());
  world.OnWs(Point(0.6, 0.1, 0.7));
  const planning::CollisionWorld sensed = world.Sensed();
  ASSERT_EQ(sensed.primitives().size(), 1u);
  // The base stands 0.5 m up: the point's cell is 0.2 m above the base, within one 5 cm cell.
  EXPECT_NEAR(sensed.primitives()[0].X_WO.translation().z(), 0.2, 0.05);
  clock_.AdvanceNs(1'000'000'000);  // 1 s > ws_memory_s (0.5 s)
  EXPECT_TRUE(world.Sensed().primitives().empty());
}

TEST_F(CellWorldTest, ItemsInUnknownFramesAreCountedNotUsed) {
  CellWorld world = MakeWorld();
  world.OnWs(Point(0.6, 0.1, 0.7, hi::FrameId{42}));
  EXPECT_EQ(world.rejected(), 1u);
  EXPECT_TRUE(world.Sensed().primitives().empty());
}

TEST_F(CellWorldTest, PresenceAreasHoldUntilReportedFree) {
  CellWorld world = MakeWorld();
  hi::PresenceInfo presence{
      hi::Area3D{hi::WorldPosition{{}, {0.4, -0.1, 0.5}}, hi::WorldPosition{{}, {0.6, 0.1, 0.9}}}, true};
  world.OnWs(hi::WsRecognitionResult{{presence}});
  ASSERT_EQ(world.Sensed().primitives().size(), 1u);
  EXPECT_EQ(world.Sensed().primitives()[0].name, "ws-presence1");
  presence.present = false;
  world.OnWs(hi::WsRecognitionResult{{presence}});
  EXPECT_TRUE(world.Sensed().primitives().empty());
}

TEST_F(CellWorldTest, SensedClearOfDropsTheCellsTheArmAlreadyTouches) {
  CellWorld world = MakeWorld();
  const Eigen::VectorXd q = (Eigen::VectorXd(6) << 0.0, -1.2, 1.5, -1.9, -1.57, 0.0).finished();
  const Eigen::Vector3d tcp = TcpInWorld(q);
  world.OnWs(Point(tcp.x(), tcp.y(), tcp.z()));
  world.OnWs(Point(tcp.x(), tcp.y(), tcp.z() - 0.4));
  EXPECT_EQ(world.Sensed().primitives().size(), 2u);
  EXPECT_EQ(world.SensedClearOf(q).primitives().size(), 1u);
}

TEST_F(CellWorldTest, PathWatchBlocksOnAnObstacleAheadNotOnOnePassed) {
  CellWorld world = MakeWorld();
  const Eigen::VectorXd a = (Eigen::VectorXd(6) << 0.0, -1.2, 1.5, -1.9, -1.57, 0.0).finished();
  Eigen::VectorXd b = a;
  b[0] = 1.0;
  std::vector<Eigen::VectorXd> samples;
  for (int i = 0; i <= 10; ++i) samples.push_back(a + (b - a) * (i / 10.0));
  world.watch().Watch(samples);
  const Eigen::Vector3d end = TcpInWorld(b);
  world.OnWs(Point(end.x(), end.y(), end.z()));  // on the last sample: ahead
  EXPECT_TRUE(world.watch().blocked());

  // An obstacle on a sample already passed does not block what is left; one ahead does.
  world.watch().Watch(samples);
  world.watch().Advance(samples, samples[6]);
  clock_.AdvanceNs(1'000'000'000);
  const Eigen::Vector3d passed = TcpInWorld(samples[3]);
  world.OnWs(Point(passed.x(), passed.y(), passed.z()));
  EXPECT_FALSE(world.watch().blocked());
  const Eigen::Vector3d ahead = TcpInWorld(samples[9]);
  world.OnWs(Point(ahead.x(), ahead.y(), ahead.z()));
  EXPECT_TRUE(world.watch().blocked());
  clock_.AdvanceNs(1'000'000'000);
  world.watch().Clear();
  world.OnWs(Point(end.x(), end.y(), end.z()));
  EXPECT_FALSE(world.watch().blocked());  // no watch
}

TEST(CarriedPartFor, UniformBoxPayloadAtTheGraspAndSpheresAtTheTool) {
  const robot::RobotModel model =
      robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) + "/datasets/robots/ur5e_vacuum.urdf");
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-0.02, -0.03, 0.0), Eigen::Vector3d(0.02, 0.03, 0.04));
  Eigen::Isometry3d X_MG = Eigen::Isometry3d::Identity();  // TCP at the part's origin, z into it
  X_MG.translation() = Eigen::Vector3d(0.0, 0.0, 0.04);    // on its top face
  X_MG.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const CarriedPart part = CarriedPartFor(model, box, 0.5, X_MG);
  EXPECT_DOUBLE_EQ(part.payload.mass, 0.5);
  // The box's centre is 2 cm below the top face: 2 cm along the TCP's z (into the part).
  EXPECT_LT((part.payload.com_in_tcp - Eigen::Vector3d(0, 0, 0.02)).norm(), 1e-12);
  // I_xx = m (b² + c²) / 12 about the box's own x (= the TCP's x, the flip keeps it).
  EXPECT_NEAR(part.payload.inertia_about_com(0, 0), 0.5 * (0.06 * 0.06 + 0.04 * 0.04) / 12.0, 1e-12);
  ASSERT_TRUE(part.model);
  EXPECT_GT(part.model->links()[model.tip_link_index()].spheres.size(),
            model.links()[model.tip_link_index()].spheres.size());

  const CarriedPart massless = CarriedPartFor(model, box, 0.0, X_MG);
  EXPECT_EQ(massless.payload.mass, 0.0);
  EXPECT_TRUE(massless.model);
  EXPECT_FALSE(CarriedPartFor(model, Eigen::AlignedBox3d{}, 0.5, X_MG).model);
}

}  // namespace
}  // namespace hcm::manipulation
