// Test helper (not a test unit): RK4 closed-loop simulation of an ArmController on a robot plant.
// The plant is robot/'s ABA on a (possibly perturbed) RobotModel, with the plant's joint friction consumed;
// the torque is held over each control period (zero-order hold), RK4 with `substeps` steps per period.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "hcm/control/arm_controller.hpp"
#include "hcm/robot/dynamics.hpp"
#include "hcm/robot/kinematics.hpp"
#include "hcm/robot/model.hpp"
#include "test_trajectories.hpp"

namespace hcm::control::testing {

inline std::string RobotPath(const std::string& name) {
  return std::string(HCM_SOURCE_DIR) + "/datasets/robots/" + name + ".urdf";
}

struct Plant {
  const robot::RobotModel& model;
  robot::RobotData data;
  bool friction = true;
  Eigen::VectorXd q, qd;

  Plant(const robot::RobotModel& m, const Eigen::VectorXd& q0)
      : model(m), data(m), q(q0), qd(Eigen::VectorXd::Zero(m.dof())) {}

  Eigen::VectorXd Accel(const Eigen::VectorXd& qq, const Eigen::VectorXd& vv, const Eigen::VectorXd& tau) {
    Eigen::VectorXd t = tau;
    if (friction) {
      for (int j = 0; j < model.dof(); ++j) t[j] -= model.joints()[j].friction.Torque(vv[j]);
    }
    return robot::Aba(model, data, qq, vv, t);
  }

  void Step(const Eigen::VectorXd& tau, double dt, int substeps = 1) {
    const double h = dt / substeps;
    for (int s = 0; s < substeps; ++s) {
      const Eigen::VectorXd k1q = qd, k1v = Accel(q, qd, tau);
      const Eigen::VectorXd k2q = qd + 0.5 * h * k1v, k2v = Accel(q + 0.5 * h * k1q, k2q, tau);
      const Eigen::VectorXd k3q = qd + 0.5 * h * k2v, k3v = Accel(q + 0.5 * h * k2q, k3q, tau);
      const Eigen::VectorXd k4q = qd + h * k3v, k4v = Accel(q + h * k3q, k4q, tau);
      q += h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q);
      qd += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
  }
};

// A moderate rest-to-rest test motion for each robot, inside its limits.
inline SmoothPath TestPath(const std::string& robot, double duration = 3.0) {
  SmoothPath p;
  p.duration = duration;
  if (robot == "panda") {
    p.q0.resize(7);
    p.q0 << 0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8;
    p.delta.resize(7);
    p.delta << 0.9, 0.6, -0.5, 0.5, 0.7, -0.5, 0.8;
    p.bow.resize(7);
    p.bow << 0.2, -0.15, 0.2, 0.1, -0.2, 0.15, 0.2;
  } else {
    p.q0.resize(6);
    p.q0 << 0.0, -1.2, 1.4, -1.6, -1.5, 0.0;
    p.delta.resize(6);
    p.delta << 1.0, 0.5, -0.6, 0.6, 0.8, -0.8;
    p.bow.resize(6);
    p.bow << 0.2, -0.15, 0.2, 0.1, -0.2, 0.15;
  }
  return p;
}

// The riskiest category the surrounding subsystem reports at time t; std::nullopt = silent.
using ReportSchedule = std::function<std::optional<AreaCategory>(double t)>;

struct TickRecord {
  double t;
  Eigen::VectorXd q, qd, tau;
  JointReference ref;
  AreaCategory category;
  double tcp_speed;  // actual ‖v_TCP‖ (m/s)
};

// Runs the closed loop for `seconds`, reporting every `report_period`, recording every tick.
inline std::vector<TickRecord> RunClosedLoop(ArmController& controller, Plant& plant, double seconds,
                                             const ReportSchedule& schedule, double report_period = 0.01,
                                             double t0 = 0.0) {
  const double dt = controller.config().dt;
  const int n = static_cast<int>(std::lround(seconds / dt));
  const int report_every = std::max(1, static_cast<int>(std::lround(report_period / dt)));
  std::vector<TickRecord> log;
  log.reserve(n);
  robot::RobotData kin(plant.model);
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i * dt;
    if (i % report_every == 0) {
      if (auto c = schedule(t)) controller.OnSurroundingReport(*c, t);
    }
    const TickOutput& out = controller.Tick(plant.q, plant.qd, t);
    const robot::Vector6d twist =
        robot::TcpTwist(plant.model, kin, plant.q, plant.qd, robot::JacobianFrame::kWorldAligned);
    log.push_back(
        {t, plant.q, plant.qd, out.tau, controller.reference(), out.category, twist.head<3>().norm()});
    plant.Step(out.tau, dt);
  }
  return log;
}

inline double MaxTrackingError(const std::vector<TickRecord>& log) {
  double e = 0.0;
  for (const auto& r : log) e = std::max(e, (r.ref.q - r.q).cwiseAbs().maxCoeff());
  return e;
}

// Largest |Δτ/dt| over the log, per joint maximum, skipping the first tick (no torque before it).
inline Eigen::VectorXd MaxTorqueRate(const std::vector<TickRecord>& log, double dt) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(log.front().tau.size());
  for (size_t i = 2; i < log.size(); ++i) m = m.cwiseMax(((log[i].tau - log[i - 1].tau) / dt).cwiseAbs());
  return m;
}

}  // namespace hcm::control::testing
