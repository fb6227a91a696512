// Test helper (not a test unit): smooth rest-to-rest joint trajectories with analytic derivatives.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "hcm/control/joint_trajectory.hpp"

namespace hcm::control::testing {

// q(s) = q0 + Δ p(u) + A·4 (p - p²), u = s / T, with the 7th-order smoothstep p (zero 1st..3rd derivatives at
// both ends): a curved path in joint space that starts and ends at rest.
struct SmoothPath {
  Eigen::VectorXd q0, delta, bow;
  double duration = 2.0;

  // Analytic q, q', q'' at path time s.
  void Eval(double s, Eigen::VectorXd& q, Eigen::VectorXd& dq, Eigen::VectorXd& ddq) const {
    const double T = duration;
    const double u = std::clamp(s / T, 0.0, 1.0);
    const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u, u6 = u5 * u, u7 = u6 * u;
    const double p = 35 * u4 - 84 * u5 + 70 * u6 - 20 * u7;
    const double p1 = (140 * u3 - 420 * u4 + 420 * u5 - 140 * u6) / T;
    const double p2 = (420 * u2 - 1680 * u3 + 2100 * u4 - 840 * u5) / (T * T);
    const double r = 4 * (p - p * p), r1 = 4 * p1 * (1 - 2 * p), r2 = 4 * (p2 * (1 - 2 * p) - 2 * p1 * p1);
    q = q0 + delta * p + bow * r;
    dq = delta * p1 + bow * r1;
    ddq = delta * p2 + bow * r2;
  }

  JointTrajectory Sampled(double dt = 1e-3) const {
    const int n = static_cast<int>(std::lround(duration / dt)) + 1;
    JointTrajectory t;
    t.dt = dt;
    const int dof = static_cast<int>(q0.size());
    t.positions.resize(dof, n);
    t.velocities.resize(dof, n);
    t.accelerations.resize(dof, n);
    Eigen::VectorXd q, dq, ddq;
    for (int i = 0; i < n; ++i) {
      Eval(i * dt, q, dq, ddq);
      t.positions.col(i) = q;
      t.velocities.col(i) = dq;
      t.accelerations.col(i) = ddq;
    }
    return t;
  }
};

inline SmoothPath DefaultPath(int dof, double duration = 2.0) {
  SmoothPath p;
  p.q0 = Eigen::VectorXd::LinSpaced(dof, -0.5, 0.5);
  p.delta = Eigen::VectorXd::LinSpaced(dof, 0.8, -0.6);
  p.bow = Eigen::VectorXd::LinSpaced(dof, 0.3, 0.1);
  p.duration = duration;
  return p;
}

}  // namespace hcm::control::testing
