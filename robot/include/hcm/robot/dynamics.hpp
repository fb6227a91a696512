// Rigid-body dynamics of the chain, in joint space:
//     M(q) q̈ + h(q, q̇) = τ,    h = C(q, q̇) q̇ + g(q)
// with M including the armature on its diagonal (so τ also contains armature·q̈), gravity from
// model.gravity(), and the run-time payload of the RobotData if one is attached. Friction is not part of
// these (see JointFriction). Vectors must have model.dof() entries and the RobotData must be made for the
// model: otherwise std::invalid_argument naming the vector and the sizes (in every build). No heap
// allocation.
#pragma once

#include <Eigen/Core>

#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::robot {

// Inverse dynamics (recursive Newton–Euler): τ = M q̈ + h. Result in data.tau.
const Eigen::VectorXd& Rnea(const RobotModel& model, RobotData& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q,
                            const Eigen::Ref<const Eigen::VectorXd>& qd,
                            const Eigen::Ref<const Eigen::VectorXd>& qdd);

// h(q, q̇) = Rnea(q, q̇, 0). Result in data.tau.
const Eigen::VectorXd& NonlinearEffects(const RobotModel& model, RobotData& data,
                                        const Eigen::Ref<const Eigen::VectorXd>& q,
                                        const Eigen::Ref<const Eigen::VectorXd>& qd);

// g(q) = Rnea(q, 0, 0). Result in data.tau.
const Eigen::VectorXd& Gravity(const RobotModel& model, RobotData& data,
                               const Eigen::Ref<const Eigen::VectorXd>& q);

// Joint-space mass matrix (composite rigid body algorithm), full symmetric, in data.mass_matrix.
const Eigen::MatrixXd& Crba(const RobotModel& model, RobotData& data,
                            const Eigen::Ref<const Eigen::VectorXd>& q);

// Forward dynamics (articulated body algorithm): q̈ = M⁻¹ (τ - h). Result in data.qdd.
const Eigen::VectorXd& Aba(const RobotModel& model, RobotData& data,
                           const Eigen::Ref<const Eigen::VectorXd>& q,
                           const Eigen::Ref<const Eigen::VectorXd>& qd,
                           const Eigen::Ref<const Eigen::VectorXd>& tau);

}  // namespace hcm::robot
