#include "hcm/robot/dynamics.hpp"

#include "internal.hpp"

namespace hcm::robot {

using internal::BodyInertia;
using internal::CrossZ;
using internal::Skew;
using internal::UpdateJointTransform;

namespace {

// Recursive Newton–Euler in body frames (classical origin accelerations, moments about the origin).
// with_velocity / with_acceleration false skip the q̇ / q̈ terms (h and g without reading the vectors).
template <bool kWithVelocity, bool kWithAcceleration>
void RneaImpl(const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
              const Eigen::Ref<const Eigen::VectorXd>* qd, const Eigen::Ref<const Eigen::VectorXd>* qdd) {
  const int n = model.dof();
  internal::CheckJointVector(model, q, "q");
  internal::CheckData(model, data);
  Eigen::Vector3d w_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d dw_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d dv_p = -model.gravity();
  for (int i = 0; i < n; ++i) {
    RobotData::BodyState& s = data.body[i];
    const bool rotational = model.joints()[i].IsRotational();
    UpdateJointTransform(model.bodies()[i], rotational, q(i), s);
    const Eigen::Matrix3d& R = s.R_parent;
    const Eigen::Vector3d& p = s.p_parent;
    Eigen::Vector3d dv_origin = dv_p + dw_p.cross(p);
    if (kWithVelocity) dv_origin += w_p.cross(w_p.cross(p));
    s.dv.noalias() = R.transpose() * dv_origin;
    if (kWithVelocity) {
      s.w.noalias() = R.transpose() * w_p;
    } else {
      s.w.setZero();
    }
    s.dw.noalias() = R.transpose() * dw_p;
    const double qd_i = kWithVelocity ? (*qd)(i) : 0.0;
    const double qdd_i = kWithAcceleration ? (*qdd)(i) : 0.0;
    if (rotational) {
      if (kWithVelocity) {
        s.dw -= CrossZ(s.w) * qd_i;  // (Rᵀ w_p) × z q̇ = −z × (Rᵀ w_p) q̇
        s.w.z() += qd_i;
      }
      if (kWithAcceleration) s.dw.z() += qdd_i;
    } else {
      if (kWithVelocity) s.dv -= 2.0 * qd_i * CrossZ(s.w);
      if (kWithAcceleration) s.dv.z() += qdd_i;
    }
    const SpatialInertia& I = BodyInertia(model, data, i);
    s.f = I.mass * s.dv + s.dw.cross(I.first_moment);
    s.n.noalias() = I.about_origin * s.dw;
    s.n += I.first_moment.cross(s.dv);
    if (kWithVelocity) {
      s.f += s.w.cross(s.w.cross(I.first_moment));
      s.n += s.w.cross(I.about_origin * s.w);
    }
    w_p = s.w;
    dw_p = s.dw;
    dv_p = s.dv;
  }
  for (int i = n - 1; i >= 0; --i) {
    RobotData::BodyState& s = data.body[i];
    const bool rotational = model.joints()[i].IsRotational();
    data.tau(i) = rotational ? s.n.z() : s.f.z();
    if (kWithAcceleration) data.tau(i) += model.joints()[i].armature * (*qdd)(i);
    if (i > 0) {
      RobotData::BodyState& parent = data.body[i - 1];
      const Eigen::Vector3d f_in_parent = s.R_parent * s.f;
      parent.f += f_in_parent;
      parent.n.noalias() += s.R_parent * s.n;
      parent.n += s.p_parent.cross(f_in_parent);
    }
  }
}

}  // namespace

const Eigen::VectorXd& Rnea(const RobotModel& model, RobotData& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q,
                            const Eigen::Ref<const Eigen::VectorXd>& qd,
                            const Eigen::Ref<const Eigen::VectorXd>& qdd) {
  internal::CheckJointVector(model, qd, "qd");
  internal::CheckJointVector(model, qdd, "qdd");
  RneaImpl<true, true>(model, data, q, &qd, &qdd);
  return data.tau;
}

const Eigen::VectorXd& NonlinearEffects(const RobotModel& model, RobotData& data,
                                        const Eigen::Ref<const Eigen::VectorXd>& q,
                                        const Eigen::Ref<const Eigen::VectorXd>& qd) {
  internal::CheckJointVector(model, qd, "qd");
  RneaImpl<true, false>(model, data, q, &qd, nullptr);
  return data.tau;
}

const Eigen::VectorXd& Gravity(const RobotModel& model, RobotData& data,
                               const Eigen::Ref<const Eigen::VectorXd>& q) {
  RneaImpl<false, false>(model, data, q, nullptr, nullptr);
  return data.tau;
}

const Eigen::MatrixXd& Crba(const RobotModel& model, RobotData& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int n = model.dof();
  internal::CheckJointVector(model, q, "q");
  internal::CheckData(model, data);
  for (int i = 0; i < n; ++i) {
    RobotData::BodyState& s = data.body[i];
    UpdateJointTransform(model.bodies()[i], model.joints()[i].IsRotational(), q(i), s);
    const SpatialInertia& I = BodyInertia(model, data, i);
    s.mc = I.mass;
    s.hc = I.first_moment;
    s.Ic = I.about_origin;
  }
  Eigen::MatrixXd& M = data.mass_matrix;
  for (int i = n - 1; i >= 0; --i) {
    RobotData::BodyState& s = data.body[i];
    // F = Ic S_i (moment about the origin, force), in frame i.
    Eigen::Vector3d moment, force;
    if (model.joints()[i].IsRotational()) {
      moment = s.Ic.col(2);
      force = CrossZ(s.hc);
    } else {
      moment = -CrossZ(s.hc);
      force = Eigen::Vector3d(0.0, 0.0, s.mc);
    }
    M(i, i) = (model.joints()[i].IsRotational() ? moment.z() : force.z()) + model.joints()[i].armature;
    for (int j = i; j > 0; --j) {
      const RobotData::BodyState& sj = data.body[j];
      const Eigen::Vector3d f_parent = sj.R_parent * force;
      moment = sj.R_parent * moment + sj.p_parent.cross(f_parent);
      force = f_parent;
      const double value = model.joints()[j - 1].IsRotational() ? moment.z() : force.z();
      M(j - 1, i) = value;
      M(i, j - 1) = value;
    }
    if (i > 0) {
      // Composite inertia of i expressed in its parent, added to the parent's.
      RobotData::BodyState& parent = data.body[i - 1];
      const Eigen::Matrix3d& R = s.R_parent;
      const Eigen::Vector3d& p = s.p_parent;
      const Eigen::Vector3d h_rot = R * s.hc;
      const Eigen::Matrix3d P = Skew(p);
      const Eigen::Matrix3d H = Skew(h_rot);
      const Eigen::Matrix3d PH = P * H;
      parent.Ic.noalias() += R * s.Ic * R.transpose();
      parent.Ic -= PH + PH.transpose() + s.mc * P * P;
      parent.hc += h_rot + s.mc * p;
      parent.mc += s.mc;
    }
  }
  return M;
}

const Eigen::VectorXd& Aba(const RobotModel& model, RobotData& data,
                           const Eigen::Ref<const Eigen::VectorXd>& q,
                           const Eigen::Ref<const Eigen::VectorXd>& qd,
                           const Eigen::Ref<const Eigen::VectorXd>& tau) {
  const int n = model.dof();
  internal::CheckJointVector(model, q, "q");
  internal::CheckJointVector(model, qd, "qd");
  internal::CheckJointVector(model, tau, "tau");
  internal::CheckData(model, data);
  // Pass 1: velocities, velocity-product accelerations, rigid inertias and bias forces.
  Eigen::Vector3d w_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_p = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    RobotData::BodyState& s = data.body[i];
    const bool rotational = model.joints()[i].IsRotational();
    UpdateJointTransform(model.bodies()[i], rotational, q(i), s);
    const Eigen::Matrix3d& R = s.R_parent;
    s.w.noalias() = R.transpose() * w_p;
    s.v.noalias() = R.transpose() * (v_p + w_p.cross(s.p_parent));
    if (rotational) {
      s.w.z() += qd(i);
      s.c_w = -CrossZ(s.w) * qd(i);
      s.c_v = -CrossZ(s.v) * qd(i);
    } else {
      s.v.z() += qd(i);
      s.c_w.setZero();
      s.c_v = -CrossZ(s.w) * qd(i);
    }
    const SpatialInertia& I = BodyInertia(model, data, i);
    const Eigen::Matrix3d Hx = Skew(I.first_moment);
    s.IA.topLeftCorner<3, 3>() = I.about_origin;
    s.IA.topRightCorner<3, 3>() = Hx;
    s.IA.bottomLeftCorner<3, 3>() = Hx.transpose();
    s.IA.bottomRightCorner<3, 3>() = I.mass * Eigen::Matrix3d::Identity();
    // p = v ×* (I v): I v = [Io w + h × v; m v − h × w].
    const Eigen::Vector3d momentum_angular = I.about_origin * s.w + I.first_moment.cross(s.v);
    const Eigen::Vector3d momentum_linear = I.mass * s.v - I.first_moment.cross(s.w);
    s.pA.head<3>() = s.w.cross(momentum_angular) + s.v.cross(momentum_linear);
    s.pA.tail<3>() = s.w.cross(momentum_linear);
    w_p = s.w;
    v_p = s.v;
  }
  // Pass 2: articulated inertias, leaf to root.
  for (int i = n - 1; i >= 0; --i) {
    RobotData::BodyState& s = data.body[i];
    const int k = model.joints()[i].IsRotational() ? 2 : 5;
    s.U = s.IA.col(k);
    s.D = s.U(k) + model.joints()[i].armature;
    s.u = tau(i) - s.pA(k);
    if (i == 0) break;
    const double inv_D = 1.0 / s.D;
    // Ia = IA − U Uᵀ / D, block by block (only the three independent 3×3 blocks are needed).
    const Eigen::Vector3d U_w = s.U.head<3>(), U_v = s.U.tail<3>();
    const Eigen::Vector3d U_w_scaled = inv_D * U_w;
    const Eigen::Matrix3d Ia_A = s.IA.topLeftCorner<3, 3>() - U_w_scaled * U_w.transpose();
    const Eigen::Matrix3d Ia_B = s.IA.topRightCorner<3, 3>() - U_w_scaled * U_v.transpose();
    const Eigen::Matrix3d Ia_C = s.IA.bottomRightCorner<3, 3>() - (inv_D * U_v) * U_v.transpose();
    // pa = pA + Ia c + U u / D.
    const double u_scaled = s.u * inv_D;
    const Eigen::Vector3d pa_n = s.pA.head<3>() + Ia_A * s.c_w + Ia_B * s.c_v + u_scaled * U_w;
    const Eigen::Vector3d pa_f = s.pA.tail<3>() + Ia_B.transpose() * s.c_w + Ia_C * s.c_v + u_scaled * U_v;
    // Transform to the parent frame: I_p = Xᵀ Ia X (blocks), p_p = Xᵀ pa.
    const Eigen::Matrix3d& R = s.R_parent;
    const Eigen::Matrix3d P = Skew(s.p_parent);
    const Eigen::Matrix3d A = R * Ia_A * R.transpose();
    const Eigen::Matrix3d B = R * Ia_B * R.transpose();
    const Eigen::Matrix3d C = R * Ia_C * R.transpose();
    const Eigen::Matrix3d BPC = B + P * C;
    RobotData::BodyState& parent = data.body[i - 1];
    parent.IA.topLeftCorner<3, 3>() += A + P * B.transpose() - BPC * P;
    parent.IA.topRightCorner<3, 3>() += BPC;
    parent.IA.bottomLeftCorner<3, 3>() += BPC.transpose();
    parent.IA.bottomRightCorner<3, 3>() += C;
    const Eigen::Vector3d f = R * pa_f;
    parent.pA.head<3>() += R * pa_n + s.p_parent.cross(f);
    parent.pA.tail<3>() += f;
  }
  // Pass 3: accelerations, root to leaf. Base acceleration = −gravity (spatial).
  Eigen::Vector3d a_w = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_v = -model.gravity();
  for (int i = 0; i < n; ++i) {
    RobotData::BodyState& s = data.body[i];
    const Eigen::Matrix3d& R = s.R_parent;
    Eigen::Vector3d aw = R.transpose() * a_w + s.c_w;
    Eigen::Vector3d av = R.transpose() * (a_v + a_w.cross(s.p_parent)) + s.c_v;
    const double qdd = (s.u - s.U.head<3>().dot(aw) - s.U.tail<3>().dot(av)) / s.D;
    data.qdd(i) = qdd;
    if (model.joints()[i].IsRotational()) {
      aw.z() += qdd;
    } else {
      av.z() += qdd;
    }
    a_w = aw;
    a_v = av;
  }
  return data.qdd;
}

}  // namespace hcm::robot
