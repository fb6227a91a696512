#include "hcm/control/joint_trajectory.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <sstream>

namespace hcm::control {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

// Quintic on [0, 1] in the normalised parameter u = (s - s_i)/h: p(u) = Σ c_j u^j, with derivatives wrt s.
void EvalSegment(const JointTrajectory& t, int i, double u, Eigen::Ref<Eigen::VectorXd> q,
                 Eigen::Ref<Eigen::VectorXd> dq, Eigen::Ref<Eigen::VectorXd> ddq,
                 Eigen::Ref<Eigen::VectorXd>* dddq) {
  const double h = t.dt;
  const double h2 = h * h;
  const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u;
  const int n = t.dof();
  for (int j = 0; j < n; ++j) {
    const double p0 = t.positions(j, i), p1 = t.positions(j, i + 1);
    const double v0 = t.velocities(j, i) * h, v1 = t.velocities(j, i + 1) * h;
    const double a0 = t.accelerations(j, i) * h2, a1 = t.accelerations(j, i + 1) * h2;
    const double dp = p1 - p0;
    const double c0 = p0, c1 = v0, c2 = 0.5 * a0;
    const double c3 = 10.0 * dp - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
    const double c4 = -15.0 * dp + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
    const double c5 = 6.0 * dp - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
    q[j] = c0 + c1 * u + c2 * u2 + c3 * u3 + c4 * u4 + c5 * u5;
    dq[j] = (c1 + 2.0 * c2 * u + 3.0 * c3 * u2 + 4.0 * c4 * u3 + 5.0 * c5 * u4) / h;
    ddq[j] = (2.0 * c2 + 6.0 * c3 * u + 12.0 * c4 * u2 + 20.0 * c5 * u3) / h2;
    if (dddq != nullptr) (*dddq)[j] = (6.0 * c3 + 24.0 * c4 * u + 60.0 * c5 * u2) / (h2 * h);
  }
}

}  // namespace

bool JointTrajectory::IsValid(std::string* why, int expected_dof) const {
  if (!(dt > 0.0 && std::isfinite(dt))) {
    return Fail(why, "trajectory dt must be a positive finite time step in s, got " + std::to_string(dt));
  }
  if (positions.rows() < 1 || positions.cols() < 2) {
    std::ostringstream os;
    os << "trajectory needs at least 1 joint and 2 samples, got " << positions.rows() << " x "
       << positions.cols() << " positions";
    return Fail(why, os.str());
  }
  if (velocities.rows() != positions.rows() || velocities.cols() != positions.cols() ||
      accelerations.rows() != positions.rows() || accelerations.cols() != positions.cols()) {
    std::ostringstream os;
    os << "trajectory matrices differ in size: positions " << positions.rows() << "x" << positions.cols()
       << ", velocities " << velocities.rows() << "x" << velocities.cols() << ", accelerations "
       << accelerations.rows() << "x" << accelerations.cols() << " (all must be dof x N)";
    return Fail(why, os.str());
  }
  if (expected_dof >= 0 && positions.rows() != expected_dof) {
    std::ostringstream os;
    os << "trajectory has " << positions.rows() << " joints, the robot has " << expected_dof;
    return Fail(why, os.str());
  }
  if (!positions.allFinite() || !velocities.allFinite() || !accelerations.allFinite()) {
    return Fail(why, "trajectory contains a non-finite value (NaN or inf)");
  }
  const Eigen::Index last = positions.cols() - 1;
  const double v_end = velocities.col(last).cwiseAbs().maxCoeff();
  const double a_end = accelerations.col(last).cwiseAbs().maxCoeff();
  if (v_end > 1e-6 || a_end > 1e-3) {
    std::ostringstream os;
    os << "trajectory must end at rest (|q'| <= 1e-6 rad/s, |q''| <= 1e-3 rad/s^2 at the last sample), got "
          "max |q'| "
       << v_end << ", max |q''| " << a_end;
    return Fail(why, os.str());
  }
  return true;
}

void TrajectorySampler::Sample(double s, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> dq,
                               Eigen::Ref<Eigen::VectorXd> ddq) const {
  assert(traj_ != nullptr);
  const JointTrajectory& t = *traj_;
  const int last_interval = t.size() - 2;
  const double x = std::clamp(s, 0.0, t.duration()) / t.dt;
  const int i = std::clamp(static_cast<int>(std::floor(x)), 0, last_interval);
  EvalSegment(t, i, x - i, q, dq, ddq, nullptr);
}

void TrajectorySampler::Sample(double s, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> dq,
                               Eigen::Ref<Eigen::VectorXd> ddq, Eigen::Ref<Eigen::VectorXd> dddq) const {
  assert(traj_ != nullptr);
  const JointTrajectory& t = *traj_;
  const int last_interval = t.size() - 2;
  const double x = std::clamp(s, 0.0, t.duration()) / t.dt;
  const int i = std::clamp(static_cast<int>(std::floor(x)), 0, last_interval);
  EvalSegment(t, i, x - i, q, dq, ddq, &dddq);
}

}  // namespace hcm::control
