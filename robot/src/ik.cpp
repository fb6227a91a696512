#include "hcm/robot/ik.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "hcm/robot/kinematics.hpp"

namespace hcm::robot {
namespace {

double WrapToPi(double angle) {
  angle = std::fmod(angle + M_PI, 2.0 * M_PI);
  if (angle < 0.0) angle += 2.0 * M_PI;
  return angle - M_PI;
}

// Standard DH A_i = Rz(θ) Tz(d) Tx(a) Rx(α), with cos/sin of α given (the UR α are 0 and ±π/2).
Eigen::Isometry3d DhCs(double theta, double d, double a, double ca, double sa) {
  Eigen::Isometry3d X;
  double st, ct;
  ::sincos(theta, &st, &ct);
  X.matrix() << ct, -st * ca, st * sa, a * ct, st, ct * ca, -ct * sa, a * st, 0, sa, ca, d, 0, 0, 0, 1;
  return X;
}

Eigen::Isometry3d Dh(double theta, double d, double a, double alpha) {
  return DhCs(theta, d, a, std::cos(alpha), std::sin(alpha));
}

double Param(const RobotModel& model, const char* key) {
  const auto& values = model.analytic_ik().values;
  auto it = values.find(key);
  if (it == values.end()) {
    throw std::invalid_argument("analytic IK for '" + model.name() + "': analytic_ik." + key +
                                " missing in the limits YAML");
  }
  return it->second;
}

std::vector<Eigen::VectorXd> WithinLimits(const RobotModel& model,
                                          const std::vector<Eigen::VectorXd>& candidates) {
  std::vector<Eigen::VectorXd> out;
  for (Eigen::VectorXd q : candidates) {
    bool ok = true;
    for (int i = 0; i < model.dof() && ok; ++i) {
      const JointLimits& lim = model.joints()[i].limits;
      // Shift rotational joints by 2π into the range when possible.
      if (model.joints()[i].IsRotational()) {
        while (q(i) < lim.position_min && q(i) + 2.0 * M_PI <= lim.position_max + 1e-12) q(i) += 2.0 * M_PI;
        while (q(i) > lim.position_max && q(i) - 2.0 * M_PI >= lim.position_min - 1e-12) q(i) -= 2.0 * M_PI;
      }
      ok = q(i) >= lim.position_min - 1e-12 && q(i) <= lim.position_max + 1e-12;
    }
    if (ok) out.push_back(q);
  }
  return out;
}

}  // namespace

const char* ToString(IkStatus status) {
  switch (status) {
    case IkStatus::kSuccess:
      return "success";
    case IkStatus::kNoConvergence:
      return "no convergence";
    case IkStatus::kUnreachable:
      return "unreachable";
    case IkStatus::kInvalidInput:
      return "invalid input";
  }
  return "?";
}

// ---------------------------------------------------------------- numeric
bool NumericIkOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (max_seeds < 1) return fail("max_seeds must be >= 1");
  if (max_solutions < 1) return fail("max_solutions must be >= 1");
  if (!(position_tolerance > 0.0) || !(orientation_tolerance > 0.0)) return fail("tolerances must be > 0");
  if (!(damping > 0.0)) return fail("damping must be > 0");
  if (!(error_damping >= 0.0)) return fail("error_damping must be >= 0");
  if (!(max_step > 0.0)) return fail("max_step must be > 0");
  if (!(distinct_tolerance > 0.0)) return fail("distinct_tolerance must be > 0");
  return true;
}

NumericIk::NumericIk(const RobotModel& model, NumericIkOptions options)
    : model_(model), options_(options), data_(model), rng_(options.random_seed) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("NumericIkOptions: " + why);
  lower_ = model.PositionMin();
  upper_ = model.PositionMax();
  for (int i = 0; i < model.dof(); ++i) {
    // Random seeds for unlimited joints are drawn from [−π, π].
    if (!std::isfinite(lower_(i))) lower_(i) = -M_PI;
    if (!std::isfinite(upper_(i))) upper_(i) = M_PI;
  }
  q_.resize(model.dof());
  dq_.resize(model.dof());
}

bool NumericIk::Descend(const Eigen::Isometry3d& target, Eigen::VectorXd& q, int& iterations, double& ep,
                        double& er) {
  double checkpoint = std::numeric_limits<double>::infinity();
  for (int it = 0; it < options_.max_iterations; ++it) {
    ForwardKinematics(model_, data_, q);
    const Vector6d e = PoseError(target, data_.X_base_tcp);
    ep = e.head<3>().norm();
    er = e.tail<3>().norm();
    if (ep <= options_.position_tolerance && er <= options_.orientation_tolerance) return true;
    // Stalled (typically pinned at a joint limit): less than 10 % progress over 10 iterations -> next seed.
    if (it % 10 == 0) {
      const double norm = e.norm();
      if (norm > 0.9 * checkpoint) return false;
      checkpoint = norm;
    }
    ++iterations;
    const Matrix6Xd& J = TcpJacobian(model_, data_, JacobianFrame::kWorldAligned);
    Eigen::Matrix<double, 6, 6> A;
    A.noalias() = J * J.transpose();
    A.diagonal().array() += options_.error_damping * e.squaredNorm() + options_.damping;
    const Vector6d y = A.llt().solve(e);
    dq_.noalias() = J.transpose() * y;
    const double largest = dq_.cwiseAbs().maxCoeff();
    if (largest > options_.max_step) dq_ *= options_.max_step / largest;
    q += dq_;
    for (int i = 0; i < model_.dof(); ++i) {
      const JointLimits& lim = model_.joints()[i].limits;
      q(i) = std::min(std::max(q(i), lim.position_min), lim.position_max);
    }
  }
  ForwardKinematics(model_, data_, q);
  const Vector6d e = PoseError(target, data_.X_base_tcp);
  ep = e.head<3>().norm();
  er = e.tail<3>().norm();
  return ep <= options_.position_tolerance && er <= options_.orientation_tolerance;
}

IkResult NumericIk::Solve(const Eigen::Isometry3d& X_base_tcp_target, const Eigen::VectorXd& q_seed) {
  IkResult result;
  if (q_seed.size() != model_.dof() || !q_seed.allFinite()) {
    result.status = IkStatus::kInvalidInput;
    result.message = "seed must have " + std::to_string(model_.dof()) + " finite values";
    return result;
  }
  if (!X_base_tcp_target.matrix().allFinite()) {
    result.status = IkStatus::kInvalidInput;
    result.message = "target pose is not finite";
    return result;
  }
  double best_ep = 0.0, best_er = 0.0;
  for (int seed = 0; seed < options_.max_seeds; ++seed) {
    if (seed == 0) {
      q_ = q_seed.cwiseMax(model_.PositionMin()).cwiseMin(model_.PositionMax());
    } else {
      for (int i = 0; i < model_.dof(); ++i) {
        q_(i) = std::uniform_real_distribution<double>(lower_(i), upper_(i))(rng_);
      }
    }
    double ep = 0.0, er = 0.0;
    if (!Descend(X_base_tcp_target, q_, result.iterations, ep, er)) {
      if (result.solutions.empty() && (seed == 0 || ep + er < best_ep + best_er)) {
        best_ep = ep;
        best_er = er;
      }
      continue;
    }
    bool distinct = true;
    for (const Eigen::VectorXd& s : result.solutions) {
      if ((s - q_).cwiseAbs().maxCoeff() < options_.distinct_tolerance) distinct = false;
    }
    if (!distinct) continue;
    if (result.solutions.empty()) {
      result.position_error = ep;
      result.orientation_error = er;
    }
    result.solutions.push_back(q_);
    if (static_cast<int>(result.solutions.size()) >= options_.max_solutions) break;
  }
  if (result.solutions.empty()) {
    result.status = IkStatus::kNoConvergence;
    result.position_error = best_ep;
    result.orientation_error = best_er;
    result.message = "no seed of " + std::to_string(options_.max_seeds) + " converged (best residual " +
                     std::to_string(best_ep) + " m, " + std::to_string(best_er) + " rad)";
  } else {
    result.status = IkStatus::kSuccess;
  }
  return result;
}

// ---------------------------------------------------------------- UR 6R
UrAnalyticIk::UrAnalyticIk(const RobotModel& model) : model_(model) {
  if (model.analytic_ik().type != "ur6r" || model.dof() != 6) {
    throw std::invalid_argument("UrAnalyticIk: model '" + model.name() +
                                "' has no 'analytic_ik: {type: ur6r, ...}' section or is not 6-DOF");
  }
  d1_ = Param(model, "d1");
  a2_ = Param(model, "a2");
  a3_ = Param(model, "a3");
  d4_ = Param(model, "d4");
  d5_ = Param(model, "d5");
  d6_ = Param(model, "d6");
  auto dh_fk = [&](const Eigen::VectorXd& q) {
    return Eigen::Isometry3d(Dh(q(0), d1_, 0, M_PI / 2) * Dh(q(1), 0, a2_, 0) * Dh(q(2), 0, a3_, 0) *
                             Dh(q(3), d4_, 0, M_PI / 2) * Dh(q(4), d5_, 0, -M_PI / 2) * Dh(q(5), d6_, 0, 0));
  };
  RobotData data(model);
  ForwardKinematics(model, data, Eigen::VectorXd::Zero(6));
  X_tcp_flange_ = (dh_fk(Eigen::VectorXd::Zero(6)).inverse() * data.X_base_tcp).inverse();
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::VectorXd q(6);
    for (int i = 0; i < 6; ++i) q(i) = std::uniform_real_distribution<double>(-M_PI, M_PI)(rng);
    ForwardKinematics(model, data, q);
    const Eigen::Isometry3d predicted = dh_fk(q) * X_tcp_flange_.inverse();
    if ((predicted.matrix() - data.X_base_tcp.matrix()).cwiseAbs().maxCoeff() > 1e-9) {
      throw std::invalid_argument("UrAnalyticIk: the kinematics of model '" + model.name() +
                                  "' do not match its ur6r DH parameters (base link must be DH frame 0)");
    }
  }
}

int UrAnalyticIk::SolveAllBranches(const Eigen::Isometry3d& X_base_tcp_target,
                                   Eigen::Matrix<double, 6, 8>& out) const {
  const Eigen::Isometry3d T = X_base_tcp_target * X_tcp_flange_;  // DH frame 6 target
  const Eigen::Matrix3d& R = T.linear();
  const Eigen::Vector3d p = T.translation();
  const Eigen::Vector3d x6 = R.col(0), y6 = R.col(1), z6 = R.col(2);
  const Eigen::Vector3d p05 = p - d6_ * z6;  // wrist centre (origin of DH frame 5)
  const double r = std::hypot(p05.x(), p05.y());
  int count = 0;
  if (r < std::abs(d4_) - 1e-12) return 0;
  const double phi = std::atan2(p05.y(), p05.x());
  const double psi = std::asin(std::clamp(d4_ / r, -1.0, 1.0));
  for (int b1 = 0; b1 < 2; ++b1) {
    const double q1 = b1 == 0 ? phi + psi : phi + M_PI - psi;
    double s1, c1;
    ::sincos(q1, &s1, &c1);
    const Eigen::Isometry3d A1_inverse_T = DhCs(q1, d1_, 0, 0.0, 1.0).inverse(Eigen::Isometry) * T;
    // z1 = axis of joints 2–4 in base = [s1, −c1, 0]; z1·z6 = cos q5.
    const double c5 = std::clamp(s1 * z6.x() - c1 * z6.y(), -1.0, 1.0);
    for (int b5 = 0; b5 < 2; ++b5) {
      const double q5 = b5 == 0 ? std::acos(c5) : -std::acos(c5);
      const double s5 = (b5 == 0 ? 1.0 : -1.0) * std::sqrt(std::max(0.0, 1.0 - c5 * c5));
      double q6 = 0.0;  // wrist singular (s5 ≈ 0): q6 is free; 0 chosen
      if (std::abs(s5) > 1e-12) {
        q6 = std::atan2(-(s1 * y6.x() - c1 * y6.y()) / s5, (s1 * x6.x() - c1 * x6.y()) / s5);
      }
      // Frame 4 in frame 1: T14 = A1⁻¹ T A6⁻¹ A5⁻¹ = A2 A3 A4 (planar 3R in frame 1).
      const Eigen::Isometry3d T14 =
          A1_inverse_T * (DhCs(q5, d5_, 0, 0.0, -1.0) * DhCs(q6, d6_, 0, 1.0, 0.0)).inverse(Eigen::Isometry);
      const double px = T14(0, 3), py = T14(1, 3);
      const double q234 = std::atan2(T14(1, 0), T14(0, 0));
      const double c3 = (px * px + py * py - a2_ * a2_ - a3_ * a3_) / (2.0 * a2_ * a3_);
      if (std::abs(c3) > 1.0 + 1e-9) continue;
      const double q3_abs = std::acos(std::clamp(c3, -1.0, 1.0));
      for (int b3 = 0; b3 < 2; ++b3) {
        const double q3 = b3 == 0 ? q3_abs : -q3_abs;
        const double q2 = std::atan2(py, px) - std::atan2(a3_ * std::sin(q3), a2_ + a3_ * std::cos(q3));
        const double q4 = q234 - q2 - q3;
        out.col(count++) << WrapToPi(q1), WrapToPi(q2), WrapToPi(q3), WrapToPi(q4), WrapToPi(q5),
            WrapToPi(q6);
      }
    }
  }
  return count;
}

IkResult UrAnalyticIk::Solve(const Eigen::Isometry3d& X_base_tcp_target) const {
  IkResult result;
  Eigen::Matrix<double, 6, 8> branches;
  const int count = SolveAllBranches(X_base_tcp_target, branches);
  std::vector<Eigen::VectorXd> candidates;
  for (int k = 0; k < count; ++k) candidates.emplace_back(branches.col(k));
  result.solutions = WithinLimits(model_, candidates);
  if (result.solutions.empty()) {
    result.status = IkStatus::kUnreachable;
    result.message = count == 0 ? "pose outside the UR workspace" : "all branches violate joint limits";
  } else {
    result.status = IkStatus::kSuccess;
  }
  return result;
}

// ---------------------------------------------------------------- SCARA
// Model form (checked): X_base_tcp(q) = Tz(s q3) · Rz(q1) Tx(a1) Rz(q2) Tx(a2) Rz(q4) · K with K constant.
ScaraAnalyticIk::ScaraAnalyticIk(const RobotModel& model) : model_(model) {
  if (model.analytic_ik().type != "scara" || model.dof() != 4 || model.joints()[2].IsRotational()) {
    throw std::invalid_argument(
        "ScaraAnalyticIk: model '" + model.name() +
        "' has no 'analytic_ik: {type: scara, a1, a2}' section or is not an RRPR arm");
  }
  a1_ = Param(model, "a1");
  a2_ = Param(model, "a2");
  RobotData data(model);
  ForwardKinematics(model, data, Eigen::Vector4d::Zero());
  const Eigen::Isometry3d X0 = data.X_base_tcp;
  ForwardKinematics(model, data, Eigen::Vector4d(0, 0, 1e-3, 0));
  prismatic_sign_ = data.X_base_tcp.translation().z() > X0.translation().z() ? 1.0 : -1.0;
  const Eigen::Isometry3d K = Eigen::Translation3d(-(a1_ + a2_), 0, 0) * X0;
  K_inverse_ = K.inverse();
  auto form = [&](const Eigen::Vector4d& q) {
    return Eigen::Isometry3d(
        Eigen::Translation3d(0, 0, prismatic_sign_ * q(2)) *
        Eigen::AngleAxisd(q(0), Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(a1_, 0, 0) *
        Eigen::AngleAxisd(q(1), Eigen::Vector3d::UnitZ()) * Eigen::Translation3d(a2_, 0, 0) *
        Eigen::AngleAxisd(q(3), Eigen::Vector3d::UnitZ()) * K);
  };
  std::mt19937 rng(9);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::Vector4d q = Eigen::Vector4d::Random();
    q(2) = 0.1 * std::abs(q(2));
    ForwardKinematics(model, data, q);
    if ((form(q).matrix() - data.X_base_tcp.matrix()).cwiseAbs().maxCoeff() > 1e-9) {
      throw std::invalid_argument("ScaraAnalyticIk: the kinematics of model '" + model.name() +
                                  "' are not a SCARA with arm lengths a1, a2 about vertical axes");
    }
  }
}

IkResult ScaraAnalyticIk::Solve(const Eigen::Isometry3d& X_base_tcp_target) const {
  IkResult result;
  const Eigen::Isometry3d M = X_base_tcp_target * K_inverse_;
  if (std::abs(M(2, 2) - 1.0) > 1e-9) {
    result.status = IkStatus::kUnreachable;
    char text[160];
    std::snprintf(text, sizeof text,
                  "the tool axis is %.1f deg from the SCARA's vertical; a 4-axis SCARA turns its tool about "
                  "the vertical only",
                  std::acos(std::clamp(M(2, 2), -1.0, 1.0)) * 180.0 / M_PI);
    result.message = text;
    return result;
  }
  const double x = M(0, 3), y = M(1, 3);
  const double q3 = M(2, 3) / prismatic_sign_;
  const double yaw = std::atan2(M(1, 0), M(0, 0));
  const double c2 = (x * x + y * y - a1_ * a1_ - a2_ * a2_) / (2.0 * a1_ * a2_);
  if (std::abs(c2) > 1.0 + 1e-9) {
    result.status = IkStatus::kUnreachable;
    result.message = "target outside the SCARA's reach";
    return result;
  }
  std::vector<Eigen::VectorXd> candidates;
  const double q2_abs = std::acos(std::clamp(c2, -1.0, 1.0));
  for (double q2 : {q2_abs, -q2_abs}) {
    const double q1 = std::atan2(y, x) - std::atan2(a2_ * std::sin(q2), a1_ + a2_ * std::cos(q2));
    Eigen::VectorXd q(4);
    q << WrapToPi(q1), WrapToPi(q2), q3, WrapToPi(yaw - q1 - q2);
    candidates.push_back(q);
    if (q2_abs == 0.0) break;
  }
  result.solutions = WithinLimits(model_, candidates);
  if (result.solutions.empty()) {
    result.status = IkStatus::kUnreachable;
    result.message = "both elbow branches violate joint limits";
  } else {
    result.status = IkStatus::kSuccess;
  }
  return result;
}

std::optional<Eigen::VectorXd> ChooseSolution(const RobotModel& model,
                                              const std::vector<Eigen::VectorXd>& solutions,
                                              const Eigen::VectorXd& reference) {
  std::optional<Eigen::VectorXd> best;
  double best_distance = 0.0;
  for (Eigen::VectorXd q : solutions) {
    if (q.size() != model.dof() || reference.size() != model.dof()) continue;
    bool ok = true;
    for (int i = 0; i < model.dof() && ok; ++i) {
      const JointLimits& lim = model.joints()[i].limits;
      if (model.joints()[i].IsRotational()) {
        // The 2π-copy nearest the reference, if it is within limits.
        const double shifted = q(i) + 2.0 * M_PI * std::round((reference(i) - q(i)) / (2.0 * M_PI));
        if (shifted >= lim.position_min && shifted <= lim.position_max) q(i) = shifted;
      }
      ok = q(i) >= lim.position_min - 1e-12 && q(i) <= lim.position_max + 1e-12;
    }
    if (!ok) continue;
    const double distance = (q - reference).norm();
    if (!best || distance < best_distance) {
      best = q;
      best_distance = distance;
    }
  }
  return best;
}

}  // namespace hcm::robot
