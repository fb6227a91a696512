#include "hcm/robot/dynamics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <atomic>
#include <cstdlib>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfdsolver_recursive_newton_euler.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <new>
#include <random>

#include "hcm/robot/data.hpp"
#include "hcm/robot/kinematics.hpp"
#include "hcm/robot/model.hpp"
#include "kdl_from_urdf.hpp"
#include "test_robots.hpp"

// Counting global allocator: proves the dynamics allocate nothing after RobotData is built. (GCC flags the
// malloc/free pairing of a replaced operator new/delete once inlined; the pairing is correct here.)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace hcm::robot {
namespace {

using testing::kRobots;
using testing::RandomQ;

KDL::JntArray ToKdl(const Eigen::VectorXd& v) {
  KDL::JntArray out(v.size());
  out.data = v;
  return out;
}

struct RobotCase {
  const char* file;
  const char* tip;
};

class DynamicsVsKdl : public ::testing::TestWithParam<RobotCase> {};

TEST_P(DynamicsVsKdl, RneaCrbaAbaGravityCoriolisAgreeTo1e9) {
  const RobotCase& c = GetParam();
  const std::string path = kRobots + c.file;
  const RobotModel model = RobotModel::FromUrdfFile(path);
  const int n = model.dof();
  std::vector<double> armature(n);
  for (int i = 0; i < n; ++i) armature[i] = model.joints()[i].armature;
  const KDL::Chain chain = testing::KdlChainFromUrdf(path, c.tip, armature);
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), n);
  const KDL::Vector gravity(0, 0, -9.81);
  KDL::ChainIdSolver_RNE kdl_rne(chain, gravity);
  KDL::ChainDynParam kdl_param(chain, gravity);
  KDL::ChainFdSolver_RNE kdl_fd(chain, gravity);
  RobotData data(model);
  std::mt19937 rng(7);
  KDL::Wrenches no_wrench(chain.getNrOfSegments(), KDL::Wrench::Zero());
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    const Eigen::VectorXd qd = 2.0 * Eigen::VectorXd::Random(n);
    const Eigen::VectorXd qdd = 5.0 * Eigen::VectorXd::Random(n);
    KDL::JntArray tau_kdl(n);
    ASSERT_GE(kdl_rne.CartToJnt(ToKdl(q), ToKdl(qd), ToKdl(qdd), no_wrench, tau_kdl), 0);
    const Eigen::VectorXd tau = Rnea(model, data, q, qd, qdd);
    EXPECT_LT((tau - tau_kdl.data).cwiseAbs().maxCoeff(), 1e-9) << "rnea\n"
                                                                << tau.transpose() << "\n"
                                                                << tau_kdl.data.transpose();

    KDL::JntSpaceInertiaMatrix M_kdl(n);
    kdl_param.JntToMass(ToKdl(q), M_kdl);
    const Eigen::MatrixXd M = Crba(model, data, q);
    EXPECT_LT((M - M_kdl.data).cwiseAbs().maxCoeff(), 1e-9) << "crba";

    KDL::JntArray g_kdl(n), c_kdl(n);
    kdl_param.JntToGravity(ToKdl(q), g_kdl);
    kdl_param.JntToCoriolis(ToKdl(q), ToKdl(qd), c_kdl);
    const Eigen::VectorXd g = Gravity(model, data, q);
    EXPECT_LT((g - g_kdl.data).cwiseAbs().maxCoeff(), 1e-9) << "gravity";
    const Eigen::VectorXd h = NonlinearEffects(model, data, q, qd);
    EXPECT_LT((h - g_kdl.data - c_kdl.data).cwiseAbs().maxCoeff(), 1e-9) << "h = C qd + g";

    const Eigen::VectorXd tau_in = 20.0 * Eigen::VectorXd::Random(n);
    KDL::JntArray qdd_kdl(n);
    ASSERT_GE(kdl_fd.CartToJnt(ToKdl(q), ToKdl(qd), ToKdl(tau_in), no_wrench, qdd_kdl), 0);
    const Eigen::VectorXd a = Aba(model, data, q, qd, tau_in);
    EXPECT_LT((a - qdd_kdl.data).cwiseAbs().maxCoeff(), 1e-9 * (1.0 + a.cwiseAbs().maxCoeff())) << "aba";
  }
}

TEST_P(DynamicsVsKdl, AbaInvertsRneaAndMassMatrixIsSpd) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + GetParam().file);
  const int n = model.dof();
  RobotData data(model);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    const Eigen::VectorXd qd = 3.0 * Eigen::VectorXd::Random(n);
    const Eigen::VectorXd qdd = 10.0 * Eigen::VectorXd::Random(n);
    const Eigen::VectorXd tau = Rnea(model, data, q, qd, qdd);
    EXPECT_LT((Aba(model, data, q, qd, tau) - qdd).cwiseAbs().maxCoeff(), 1e-9);
    const Eigen::MatrixXd M = Crba(model, data, q);
    EXPECT_LT((M - M.transpose()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(M).info(), Eigen::Success);
    // M q̈ + h = τ with the same armature.
    const Eigen::VectorXd h = NonlinearEffects(model, data, q, qd);
    EXPECT_LT((M * qdd + h - tau).cwiseAbs().maxCoeff(), 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, DynamicsVsKdl,
                         ::testing::Values(RobotCase{"ur5e.urdf", "tool0"},
                                           RobotCase{"panda.urdf", "panda_link8"},
                                           RobotCase{"scara.urdf", "flange"},
                                           RobotCase{"panda_jaw.urdf", "tcp"},
                                           RobotCase{"ur5e_vacuum.urdf", "tcp"}),
                         [](const ::testing::TestParamInfo<RobotCase>& param_info) {
                           std::string name = param_info.param.file;
                           return name.substr(0, name.find('.'));
                         });

TEST(Dynamics, ArmatureAddsToDiagonalAndTorque) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda.urdf");
  const RobotModel bare = model.WithArmature(Eigen::VectorXd::Zero(7));
  RobotData data(model), bare_data(bare);
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 0.3), qd = Eigen::VectorXd::Constant(7, 0.5);
  const Eigen::VectorXd qdd = Eigen::VectorXd::LinSpaced(7, -2, 2);
  const Eigen::VectorXd tau = Rnea(model, data, q, qd, qdd);
  const Eigen::VectorXd tau_bare = Rnea(bare, bare_data, q, qd, qdd);
  EXPECT_LT((tau - tau_bare - model.Armature().cwiseProduct(qdd)).norm(), 1e-12);
  const Eigen::MatrixXd M = Crba(model, data, q);
  const Eigen::MatrixXd M_bare = Crba(bare, bare_data, q);
  EXPECT_LT((M - M_bare - Eigen::MatrixXd(model.Armature().asDiagonal())).norm(), 1e-12);
}

TEST(Dynamics, WrongSizesThrowInEveryBuild) {
  using ::testing::HasSubstr;
  using ::testing::ThrowsMessage;
  const RobotModel panda = RobotModel::FromUrdfFile(kRobots + "panda.urdf");
  const RobotModel ur5e = RobotModel::FromUrdfFile(kRobots + "ur5e.urdf");
  RobotData data(panda), ur5e_data(ur5e);
  const Eigen::VectorXd q7 = Eigen::VectorXd::Zero(7), q6 = Eigen::VectorXd::Zero(6);
  EXPECT_THAT([&] { Rnea(panda, data, q7, q6, q7); },
              ThrowsMessage<std::invalid_argument>(
                  HasSubstr("qd has 6 entries; robot '" + panda.name() + "' has 7 DOF")));
  EXPECT_THAT([&] { Gravity(panda, data, q6); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("q has 6 entries")));
  EXPECT_THAT([&] { Crba(panda, ur5e_data, q7); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("the RobotData was made for another model")));
  EXPECT_THAT([&] { ForwardKinematics(panda, data, q6); },
              ThrowsMessage<std::invalid_argument>(HasSubstr("q has 6 entries")));
}

TEST(Dynamics, PayloadAttachDetachAtRunTime) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "ur5e_jaw.urdf");
  Payload payload{2.0, Eigen::Vector3d(0.01, 0.0, 0.03), Eigen::Vector3d(0.004, 0.005, 0.003).asDiagonal()};
  const RobotModel welded = model.WithPayload(payload);
  RobotData data(model), welded_data(welded);
  const Eigen::VectorXd q = Eigen::VectorXd::LinSpaced(6, -1, 1), qd = Eigen::VectorXd::Constant(6, 0.7);
  const Eigen::VectorXd qdd = Eigen::VectorXd::LinSpaced(6, 1, -1);
  const Eigen::VectorXd without = Rnea(model, data, q, qd, qdd);
  data.AttachPayload(model, payload);
  const Eigen::VectorXd with = Rnea(model, data, q, qd, qdd);
  EXPECT_LT((with - Rnea(welded, welded_data, q, qd, qdd)).norm(), 1e-10);
  EXPECT_GT((with - without).norm(), 1.0);  // 2 kg at ~0.8 m reach changes the shoulder torque by > 1 N·m
  EXPECT_LT((Crba(model, data, q) - Crba(welded, welded_data, q)).norm(), 1e-10);
  EXPECT_LT((Aba(model, data, q, qd, with) - qdd).norm(), 1e-9);
  // Gravity torque from a point mass at the TCP: J_vᵀ (−m g).
  ForwardKinematics(model, data, q);
  const Matrix6Xd J = TcpJacobian(model, data, JacobianFrame::kWorldAligned);
  Payload point{1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()};
  data.DetachPayload(model);
  const Eigen::VectorXd g0 = Gravity(model, data, q);
  data.AttachPayload(model, point);
  const Eigen::VectorXd g1 = Gravity(model, data, q);
  EXPECT_LT((g1 - g0 - J.topRows<3>().transpose() * Eigen::Vector3d(0, 0, 9.81)).norm(), 1e-10);
  data.DetachPayload(model);
  EXPECT_LT((Rnea(model, data, q, qd, qdd) - without).norm(), 1e-12);
  try {
    data.AttachPayload(model, Payload{1.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 1, 3).asDiagonal()});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("AttachPayload: payload: principal moments"), std::string::npos)
        << e.what();
  }
}

TEST(Dynamics, NoHeapAllocationAfterConstruction) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda_vacuum.urdf");
  RobotData data(model);
  data.AttachPayload(
      model, Payload{0.5, Eigen::Vector3d(0, 0, 0.02), Eigen::Vector3d(1e-3, 1e-3, 1e-3).asDiagonal()});
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(7, 0.1), qd = Eigen::VectorXd::Constant(7, 0.2);
  const Eigen::VectorXd qdd = Eigen::VectorXd::Constant(7, 0.3);
  const long before = g_allocations.load();
  double sink = 0.0;
  for (int k = 0; k < 10; ++k) {
    ForwardKinematics(model, data, q);
    UpdateLinkPoses(model, data);
    sink += TcpJacobian(model, data, JacobianFrame::kWorldAligned)(0, 0);
    sink += TcpJacobian(model, data, JacobianFrame::kLocal)(1, 1);
    sink += FrameJacobian(model, data, 3, Eigen::Isometry3d::Identity(), JacobianFrame::kWorldAligned)(2, 2);
    sink += TcpJacobianDotTimesQdot(model, data, q, qd, JacobianFrame::kWorldAligned)(0);
    sink += TcpTwist(model, data, q, qd, JacobianFrame::kLocal)(0);
    sink += Rnea(model, data, q, qd, qdd)(0);
    sink += NonlinearEffects(model, data, q, qd)(1);
    sink += Gravity(model, data, q)(2);
    sink += Crba(model, data, q)(3, 3);
    sink += Aba(model, data, q, qd, qdd)(4);
  }
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0) << sink;
}

}  // namespace
}  // namespace hcm::robot

namespace hcm::robot {
namespace {

TEST(Dynamics, ScaledInertialsScaleTheRigidBodyPart) {
  const RobotModel model =
      RobotModel::FromUrdfFile(kRobots + "scara.urdf").WithArmature(Eigen::VectorXd::Zero(4));
  const RobotModel heavier = model.WithScaledInertials(1.3);
  RobotData data(model), heavier_data(heavier);
  const Eigen::Vector4d q(0.2, -0.4, 0.05, 1.0), qd(0.3, -0.2, 0.1, 0.5), qdd(1.0, 2.0, -1.0, 0.5);
  EXPECT_LT((Crba(heavier, heavier_data, q) - 1.3 * Crba(model, data, q)).norm(), 1e-12);
  EXPECT_LT((Rnea(heavier, heavier_data, q, qd, qdd) - 1.3 * Rnea(model, data, q, qd, qdd)).norm(), 1e-10);
}

}  // namespace
}  // namespace hcm::robot
