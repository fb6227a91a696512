#include "hcm/robot/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"
#include "test_robots.hpp"

namespace hcm::robot {
namespace {

using testing::kRobots;
using testing::RandomQ;

Eigen::Isometry3d Rx(double a) { return Eigen::Isometry3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX())); }
Eigen::Isometry3d Rz(double a) { return Eigen::Isometry3d(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ())); }
Eigen::Isometry3d T(double x, double y, double z) { return Eigen::Isometry3d(Eigen::Translation3d(x, y, z)); }

// UR standard DH: A_i = Rz(q) Tz(d) Tx(a) Rx(alpha) (UR's published table, robots.md 2.3).
Eigen::Isometry3d Ur5eDh(const Eigen::VectorXd& q) {
  const double d[] = {0.1625, 0, 0, 0.1333, 0.0997, 0.0996};
  const double a[] = {0, -0.425, -0.3922, 0, 0, 0};
  const double alpha[] = {M_PI / 2, 0, 0, M_PI / 2, -M_PI / 2, 0};
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) X = X * Rz(q(i)) * T(0, 0, d[i]) * T(a[i], 0, 0) * Rx(alpha[i]);
  return X;
}

// Franka modified DH (Craig): T = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q) Tz(d), then the flange d = 0.107.
Eigen::Isometry3d PandaMdh(const Eigen::VectorXd& q) {
  const double a[] = {0, 0, 0, 0.0825, -0.0825, 0, 0.088};
  const double d[] = {0.333, 0, 0.316, 0, 0.384, 0, 0};
  const double alpha[] = {0, -M_PI / 2, M_PI / 2, M_PI / 2, -M_PI / 2, M_PI / 2, M_PI / 2};
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 7; ++i) X = X * Rx(alpha[i]) * T(a[i], 0, 0) * Rz(q(i)) * T(0, 0, d[i]);
  return X * T(0, 0, 0.107);
}

// The synthetic SCARA, written out by hand from make_robots.py's numbers.
Eigen::Isometry3d Scara(const Eigen::VectorXd& q) {
  return T(0, 0, 0.1665) * Rz(q(0)) * T(0.325, 0, 0.1) * Rz(q(1)) * T(0.275, 0, 0) * T(0, 0, -q(2)) *
         T(0, 0, -0.08) * Rz(q(3)) * T(0, 0, -0.02) * Rx(M_PI);
}

void ExpectPoseNear(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double tol) {
  EXPECT_LE((a.translation() - b.translation()).norm(), tol);
  EXPECT_LE((a.linear() - b.linear()).norm(), tol);
}

TEST(Kinematics, ForwardKinematicsMatchesPublishedDhFormulas) {
  struct Case {
    const char* file;
    Eigen::Isometry3d (*formula)(const Eigen::VectorXd&);
  };
  std::mt19937 rng(1);
  for (const Case& c : {Case{"ur5e.urdf", Ur5eDh}, Case{"panda.urdf", PandaMdh}, Case{"scara.urdf", Scara}}) {
    SCOPED_TRACE(c.file);
    const RobotModel model = RobotModel::FromUrdfFile(kRobots + c.file);
    RobotData data(model);
    for (int trial = 0; trial < 500; ++trial) {
      Eigen::VectorXd q = RandomQ(model, rng);
      ForwardKinematics(model, data, q);
      ExpectPoseNear(data.X_base_tcp, c.formula(q), 1e-12);
    }
  }
}

TEST(Kinematics, ToolVariantTcpIsOffsetFromFlange) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "ur5e_vacuum.urdf");
  RobotData data(model);
  const Eigen::VectorXd q = Eigen::VectorXd::LinSpaced(6, -1.0, 1.0);
  ForwardKinematics(model, data, q);
  ExpectPoseNear(data.X_base_tcp, Ur5eDh(q) * T(0, 0, 0.13), 1e-12);
  UpdateLinkPoses(model, data);
  ExpectPoseNear(data.X_base_link[model.FindLink("tool0")], Ur5eDh(q), 1e-12);
  ExpectPoseNear(data.X_base_link[model.FindLink("tcp")], data.X_base_tcp, 1e-12);
  ExpectPoseNear(data.X_base_link[0], Eigen::Isometry3d::Identity(), 0.0);
}

// Central differences of FK: [dp; dθ] per joint, world-aligned.
Matrix6Xd NumericJacobian(const RobotModel& model, const Eigen::VectorXd& q, int link,
                          const Eigen::Isometry3d& X_lf) {
  RobotData data(model);
  const double eps = 1e-6;
  Matrix6Xd J(6, model.dof());
  auto pose = [&](const Eigen::VectorXd& qq) {
    ForwardKinematics(model, data, qq);
    UpdateLinkPoses(model, data);
    return Eigen::Isometry3d(data.X_base_link[link] * X_lf);
  };
  for (int i = 0; i < model.dof(); ++i) {
    Eigen::VectorXd qp = q, qm = q;
    qp(i) += eps;
    qm(i) -= eps;
    const Eigen::Isometry3d Xp = pose(qp), Xm = pose(qm);
    J.col(i) = PoseError(Xp, Xm) / (2 * eps);
  }
  return J;
}

TEST(Kinematics, JacobiansMatchFiniteDifferences) {
  std::mt19937 rng(2);
  for (const char* file : {"ur5e_jaw.urdf", "panda_vacuum.urdf", "scara.urdf"}) {
    SCOPED_TRACE(file);
    const RobotModel model = RobotModel::FromUrdfFile(kRobots + file);
    RobotData data(model);
    const int tip = model.tip_link_index();
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::VectorXd q = RandomQ(model, rng);
      const Matrix6Xd numeric = NumericJacobian(model, q, tip, model.X_tip_tcp());
      ForwardKinematics(model, data, q);
      const Matrix6Xd world = TcpJacobian(model, data, JacobianFrame::kWorldAligned);
      EXPECT_LT((world - numeric).norm(), 1e-7);
      const Matrix6Xd local = TcpJacobian(model, data, JacobianFrame::kLocal);
      const Eigen::Matrix3d Rt = data.X_base_tcp.linear().transpose();
      Matrix6Xd rotated(6, model.dof());
      rotated.topRows<3>() = Rt * numeric.topRows<3>();
      rotated.bottomRows<3>() = Rt * numeric.bottomRows<3>();
      EXPECT_LT((local - rotated).norm(), 1e-7);
      // A mid-chain link with an offset point: columns past its body are zero.
      const int mid = model.bodies()[1].link;
      const Eigen::Isometry3d X_lf = T(0.05, -0.02, 0.1) * Rx(0.3);
      const Matrix6Xd numeric_mid = NumericJacobian(model, q, mid, X_lf);
      ForwardKinematics(model, data, q);
      EXPECT_LT((FrameJacobian(model, data, mid, X_lf, JacobianFrame::kWorldAligned) - numeric_mid).norm(),
                1e-7);
      EXPECT_EQ(data.jacobian.rightCols(model.dof() - 2).norm(), 0.0);
    }
  }
}

TEST(Kinematics, JacobianDotTimesQdotMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  for (const char* file : {"ur5e.urdf", "panda_jaw.urdf", "scara_vacuum.urdf"}) {
    SCOPED_TRACE(file);
    const RobotModel model = RobotModel::FromUrdfFile(kRobots + file);
    RobotData data(model);
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::VectorXd q = RandomQ(model, rng);
      const Eigen::VectorXd qd = Eigen::VectorXd::Random(model.dof());
      for (JacobianFrame frame : {JacobianFrame::kWorldAligned, JacobianFrame::kLocal}) {
        const double eps = 1e-6;
        ForwardKinematics(model, data, q + eps * qd);
        const Matrix6Xd Jp = TcpJacobian(model, data, frame);
        ForwardKinematics(model, data, q - eps * qd);
        const Matrix6Xd Jm = TcpJacobian(model, data, frame);
        const Vector6d numeric = (Jp - Jm) * qd / (2 * eps);
        const Vector6d analytic = TcpJacobianDotTimesQdot(model, data, q, qd, frame);
        EXPECT_LT((analytic - numeric).norm(), 1e-6 * (1.0 + numeric.norm()));
        ForwardKinematics(model, data, q);
        const Vector6d twist = TcpJacobian(model, data, frame) * qd;
        EXPECT_LT((TcpTwist(model, data, q, qd, frame) - twist).norm(), 1e-12);
      }
    }
  }
}

TEST(Kinematics, MbmSpherizedUrdfsLoadAndRun) {
  const std::string mbm = std::string(HCM_SOURCE_DIR) + "/datasets/benchmarks/mbm/";
  LoadOptions options;
  options.allow_zero_mass_links = true;  // MBM's panda_link8 / panda_grasptarget declare mass 0
  const RobotModel panda = RobotModel::FromUrdfFile(mbm + "panda/panda_spherized.urdf", options);
  EXPECT_EQ(panda.dof(), 7);
  const RobotModel ur5 = RobotModel::FromUrdfFile(mbm + "ur5/ur5_spherized.urdf", options);
  EXPECT_EQ(ur5.dof(), 6);
  RobotData data(panda);
  ForwardKinematics(panda, data, Eigen::VectorXd::Zero(7));
  UpdateLinkPoses(panda, data);
  // At q = 0 the Panda flange is at x = 0.088 m, z = 0.333 + 0.316 + 0.384 - 0.107 m (Franka MDH).
  const Eigen::Vector3d flange = data.X_base_link[panda.FindLink("panda_link8")].translation();
  EXPECT_NEAR(flange.x(), 0.088, 1e-9);
  EXPECT_NEAR(flange.z(), 0.333 + 0.316 + 0.384 - 0.107, 1e-9);
}

}  // namespace
}  // namespace hcm::robot
