// ArmPlant: energy conservation of the passive arm, drive limits, hard stops, e-stop categories, payload,
// sensors, determinism and allocation-free stepping.
#if defined(__GNUC__) && !defined(__clang__)
// The counting operator new/delete below use malloc/free; GCC flags the pairing when it inlines them.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
#include "hcm/hw_sim/arm_plant.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "hcm/hw_sim/sim_clock.hpp"
#include "hcm/robot/dynamics.hpp"
#include "hcm/robot/kinematics.hpp"

// Counts heap allocations made by this test binary (to check the 1 kHz step allocates nothing).
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace hcm::hw_sim {
namespace {

using interface::HardwareStatus;
using interface::JointState;

robot::RobotModel Ur5e() {
  return robot::RobotModel::FromUrdfFile(HCM_SOURCE_DIR "/datasets/robots/ur5e.urdf");
}
robot::RobotModel Panda() {
  return robot::RobotModel::FromUrdfFile(HCM_SOURCE_DIR "/datasets/robots/panda.urdf");
}

ArmPlantConfig Frictionless() {
  ArmPlantConfig c;
  c.use_model_friction = false;
  return c;
}

JointState MakeState(int n) {
  JointState s;
  s.position.setZero(n);
  s.velocity.setZero(n);
  s.effort.setZero(n);
  return s;
}

// Passive arm (zero torque, no friction), 2 s at 1 kHz: RK4 keeps the total energy within 1e-4 J.
void ExpectEnergyConserved(robot::RobotModel model, const Eigen::VectorXd& q0) {
  ArmPlantConfig c = Frictionless();
  c.stop_stiffness = 0.0;  // the stops' spring energy is not part of KE + PE
  ArmPlant plant(std::move(model), c);
  plant.SetState(q0, Eigen::VectorXd::Zero(q0.size()));
  const double e0 = plant.KineticEnergy() + plant.PotentialEnergy();
  double max_drift = 0.0;
  double max_ke = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    plant.Step(k * 1e-3);
    max_drift = std::max(max_drift, std::abs(plant.KineticEnergy() + plant.PotentialEnergy() - e0));
    max_ke = std::max(max_ke, plant.KineticEnergy());
  }
  EXPECT_GT(max_ke, 1.0) << "the arm must actually swing for the test to mean anything";
  EXPECT_LE(max_drift, 1e-4);
}

TEST(ArmPlant, PassiveUr5eConservesEnergy) {
  Eigen::VectorXd q0(6);
  q0 << 0.3, -0.8, 0.9, -0.5, 0.7, 0.2;
  ExpectEnergyConserved(Ur5e(), q0);
}

TEST(ArmPlant, PassivePandaConservesEnergy) {
  Eigen::VectorXd q0(7);
  q0 << 0.0, 0.3, 0.0, -1.5, 0.0, 1.8, 0.5;
  ExpectEnergyConserved(Panda(), q0);
}

TEST(ArmPlant, EffortLimitClipsAndCounts) {
  ArmPlantConfig c = Frictionless();
  c.enforce_effort_rate_limits = false;
  ArmPlant plant(Ur5e(), c);
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(6);
  tau(0) = 400.0;   // limit 150
  tau(4) = -100.0;  // limit 28
  EXPECT_EQ(plant.CommandTorque(tau), HardwareStatus::kOk);
  plant.Step(1e-3);
  EXPECT_DOUBLE_EQ(plant.applied_torque()(0), 150.0);
  EXPECT_DOUBLE_EQ(plant.applied_torque()(4), -28.0);
  EXPECT_EQ(plant.counters().torque_clip_count, 2u);
  JointState s = MakeState(6);
  plant.Read(s);
  EXPECT_DOUBLE_EQ(s.effort(0), 150.0);
  // A non-finite command is applied as 0 and counted.
  tau.setZero();
  tau(1) = std::nan("");
  plant.CommandTorque(tau);
  plant.Step(2e-3);
  EXPECT_EQ(plant.applied_torque()(1), 0.0);
  EXPECT_EQ(plant.counters().torque_clip_count, 3u);
}

TEST(ArmPlant, TorqueRateLimitRampsAndCounts) {
  ArmPlant plant(Ur5e(), Frictionless());  // 1000 N·m/s from the limits YAML
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(6);
  tau(1) = 10.0;
  plant.CommandTorque(tau);
  for (int k = 1; k <= 5; ++k) {
    plant.Step(k * 1e-3);
    EXPECT_NEAR(plant.applied_torque()(1), std::min(10.0, 1.0 * k), 1e-12);
  }
  EXPECT_EQ(plant.counters().rate_clip_count, 5u);
  for (int k = 6; k <= 20; ++k) plant.Step(k * 1e-3);
  EXPECT_NEAR(plant.applied_torque()(1), 10.0, 1e-12);
  EXPECT_EQ(plant.counters().rate_clip_count, 9u);  // steps 1..9 limited, step 10 reaches 10 exactly
}

TEST(ArmPlant, HardStopHoldsAgainstAPushingTorque) {
  robot::RobotModel model = Panda();
  const double q_max = model.joints()[0].limits.position_max;
  ArmPlantConfig c = Frictionless();
  c.enforce_effort_rate_limits = false;
  ArmPlant plant(model, c);
  Eigen::VectorXd q0(7);
  q0 << q_max - 0.05, 0.0, 0.0, -1.5, 0.0, 1.8, 0.0;
  plant.SetState(q0, Eigen::VectorXd::Zero(7));
  robot::RobotData data(model);
  double max_q = -1e9;
  for (int k = 1; k <= 2000; ++k) {
    // Gravity compensation plus 20 N·m pushing joint 1 into its upper stop; light damping on the others.
    Eigen::VectorXd tau = robot::Gravity(model, data, plant.q());
    tau -= 5.0 * plant.qd();
    tau(0) += 20.0;
    plant.CommandTorque(tau);
    plant.Step(k * 1e-3);
    max_q = std::max(max_q, plant.q()(0));
  }
  EXPECT_EQ(plant.counters().stop_hit_count, 1u);
  // Static penetration = 20 / 2e4 = 1 mrad; overshoot bounded.
  EXPECT_NEAR(plant.q()(0), q_max + 20.0 / c.stop_stiffness, 2e-4);
  EXPECT_LT(max_q, q_max + 0.01);
  EXPECT_LT(std::abs(plant.qd()(0)), 1e-3);
}

TEST(ArmPlant, Category0StopBrakesAtOnceAndRecoversOnlyAfterRelease) {
  ArmPlant plant(Ur5e(), Frictionless());
  Eigen::VectorXd q0(6), qd0(6);
  q0 << 0.0, -1.2, 1.0, -1.0, 0.5, 0.0;
  qd0 << 1.0, -0.5, 0.8, 0.3, -0.6, 1.0;
  plant.SetState(q0, qd0);
  plant.TriggerEStop(StopCategory::kCategory0);
  EXPECT_EQ(plant.status(), HardwareStatus::kEmergencyStop);
  EXPECT_EQ(plant.CommandTorque(Eigen::VectorXd::Constant(6, 5.0)), HardwareStatus::kEmergencyStop);
  EXPECT_EQ(plant.counters().ignored_commands, 1u);
  for (int k = 1; k <= 100; ++k) plant.Step(k * 1e-3);
  EXPECT_EQ(plant.qd().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_TRUE(plant.applied_torque().isZero());
  // Travel under the brakes: |qd0|·T (T = 10 ms).
  EXPECT_NEAR((plant.q() - q0).cwiseAbs().maxCoeff(), 1.0 * 0.01, 1e-4);
  EXPECT_EQ(plant.Recover(), HardwareStatus::kEmergencyStop);  // input still engaged
  plant.ReleaseEStop();
  EXPECT_EQ(plant.Recover(), HardwareStatus::kOk);
  // Brakes hold until the first command; gravity does not move the arm.
  const Eigen::VectorXd q_held = plant.q();
  for (int k = 101; k <= 200; ++k) plant.Step(k * 1e-3);
  EXPECT_EQ(plant.q(), q_held);
  EXPECT_TRUE(plant.braked());
  robot::RobotData data(plant.model());
  plant.CommandTorque(robot::Gravity(plant.model(), data, q_held));
  EXPECT_FALSE(plant.braked());
  for (int k = 201; k <= 300; ++k) plant.Step(k * 1e-3);
  EXPECT_LT((plant.q() - q_held).cwiseAbs().maxCoeff(), 1e-6);  // held by gravity compensation, no sag
}

TEST(ArmPlant, Category1StopDeceleratesUnderPowerThenBrakes) {
  ArmPlant plant(Ur5e(), Frictionless());
  Eigen::VectorXd q0(6), qd0(6);
  q0 << 0.0, -1.2, 1.0, -1.0, 0.5, 0.0;
  qd0 << 0.5, -0.3, 0.4, 0.3, -0.3, 0.5;
  plant.SetState(q0, qd0);
  plant.TriggerEStop(StopCategory::kCategory1);
  EXPECT_EQ(plant.status(), HardwareStatus::kEmergencyStop);
  plant.Step(1e-3);
  EXPECT_FALSE(plant.braked());
  // Powered: the drive is braking (its torque ramps at the 1000 N·m/s rate limit from 0).
  EXPECT_NEAR(plant.applied_torque().cwiseAbs().maxCoeff(), 1.0, 1e-12);
  double previous_speed = qd0.norm();
  int k = 1;
  for (; k < 1000 && !plant.braked(); ++k) {
    plant.Step((k + 1) * 1e-3);
    if (!plant.braked()) {
      EXPECT_LE(plant.qd().norm(), previous_speed * 1.05);
      previous_speed = plant.qd().norm();
    }
  }
  EXPECT_TRUE(plant.braked());
  EXPECT_LT(k, 1000);  // stopped before the 1 s timeout
  EXPECT_GT(k, 50);    // not instantly: a controlled deceleration
  plant.Step(2.0);
  EXPECT_TRUE(plant.applied_torque().isZero());
  EXPECT_EQ(plant.qd().cwiseAbs().maxCoeff(), 0.0);
}

TEST(ArmPlant, FaultNeedsRecovery) {
  ArmPlant plant(Ur5e(), Frictionless());
  plant.InjectFault();
  EXPECT_EQ(plant.status(), HardwareStatus::kFault);
  JointState s = MakeState(6);
  EXPECT_EQ(plant.Read(s), HardwareStatus::kFault);
  plant.Step(1e-3);
  EXPECT_EQ(plant.Recover(), HardwareStatus::kOk);
}

TEST(ArmPlant, HeldPayloadChangesGravityByMassTimesLever) {
  robot::RobotModel model = Ur5e();
  ArmPlant plant(model, Frictionless());
  Eigen::VectorXd q(6);
  q << 0.2, -0.6, 0.8, -1.2, -1.57, 0.0;
  plant.SetState(q, Eigen::VectorXd::Zero(6));
  robot::Payload payload;
  payload.mass = 2.0;
  payload.inertia_about_com = Eigen::Matrix3d::Identity() * 1e-3;
  // Gravity torque of the payload at the TCP: τ_j = m g · J_z,j (g = 9.81 down): m·g·lever.
  robot::RobotData data(model);
  robot::ForwardKinematics(model, data, q);
  const Eigen::VectorXd lever_torque =
      payload.mass * 9.81 *
      robot::TcpJacobian(model, data, robot::JacobianFrame::kWorldAligned).row(2).transpose();
  const double u0 = plant.PotentialEnergy();
  plant.SetHeldPayload(payload);
  EXPECT_NEAR(plant.PotentialEnergy() - u0, payload.mass * 9.81 * plant.X_base_tcp().translation().z(), 1e-9);
  ArmPlantConfig c = Frictionless();
  c.enforce_effort_rate_limits = false;
  // Nominal gravity + payload lever torques hold the loaded arm still...
  {
    ArmPlant loaded(model, c);
    loaded.SetState(q, Eigen::VectorXd::Zero(6));
    loaded.SetHeldPayload(payload);
    const Eigen::VectorXd tau = robot::Gravity(model, data, q) + lever_torque;
    for (int k = 1; k <= 100; ++k) {
      loaded.CommandTorque(tau);
      loaded.Step(k * 1e-3);
    }
    EXPECT_LT((loaded.q() - q).cwiseAbs().maxCoeff(), 1e-9);
  }
  // ...while the nominal gravity alone lets it sag.
  {
    ArmPlant loaded(model, c);
    loaded.SetState(q, Eigen::VectorXd::Zero(6));
    loaded.SetHeldPayload(payload);
    const Eigen::VectorXd tau = robot::Gravity(model, data, q);
    for (int k = 1; k <= 100; ++k) {
      loaded.CommandTorque(tau);
      loaded.Step(k * 1e-3);
    }
    EXPECT_GT((loaded.q() - q).cwiseAbs().maxCoeff(), 1e-3);
  }
  // Unknown payload and held part combine into one body.
  const robot::Payload both = CombinePayloads(payload, payload);
  EXPECT_DOUBLE_EQ(both.mass, 4.0);
}

TEST(ArmPlant, ScaledTruePlantDiffersFromNominal) {
  robot::RobotModel nominal = Ur5e();
  ArmPlant plant(nominal.WithScaledInertials(1.2), Frictionless());
  Eigen::VectorXd q(6);
  q << 0.0, -1.0, 0.5, 0.0, 0.0, 0.0;
  plant.SetState(q, Eigen::VectorXd::Zero(6));
  ArmPlant reference(nominal, Frictionless());
  reference.SetState(q, Eigen::VectorXd::Zero(6));
  EXPECT_NEAR(plant.PotentialEnergy(), 1.2 * reference.PotentialEnergy(), 1e-9);
}

TEST(ArmPlant, FrictionDissipatesEnergy) {
  ArmPlantConfig c = Frictionless();
  c.viscous = Eigen::VectorXd::Constant(7, 0.5);
  c.coulomb = Eigen::VectorXd::Constant(7, 0.3);
  c.use_model_friction = true;  // plus the Panda's identified model
  c.stop_stiffness = 0.0;
  ArmPlant plant(Panda(), c);
  Eigen::VectorXd q0(7);
  q0 << 0.0, 0.3, 0.0, -1.5, 0.0, 1.8, 0.5;
  plant.SetState(q0, Eigen::VectorXd::Zero(7));
  double e_prev = plant.KineticEnergy() + plant.PotentialEnergy();
  for (int k = 1; k <= 1000; ++k) {
    plant.Step(k * 1e-3);
    const double e = plant.KineticEnergy() + plant.PotentialEnergy();
    EXPECT_LE(e, e_prev + 1e-9);
    e_prev = e;
  }
}

TEST(ArmPlant, EncoderQuantisationNoiseAndSeeds) {
  ArmPlantConfig c = Frictionless();
  c.encoder_resolution = 1e-3;
  ArmPlant quantised(Ur5e(), c);
  Eigen::VectorXd q(6);
  q << 0.12345, -1.0, 0.5, 0.0, 0.0, 0.0;
  quantised.SetState(q, Eigen::VectorXd::Zero(6));
  quantised.Step(1e-3);
  JointState s = MakeState(6);
  quantised.Read(s);
  EXPECT_DOUBLE_EQ(s.stamp_s, 1e-3);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(std::remainder(s.position(i), 1e-3), 0.0, 1e-12);

  ArmPlantConfig noisy = Frictionless();
  noisy.encoder_noise = 1e-4;
  noisy.velocity_noise = 1e-3;
  noisy.seed = 7;
  auto run = [&](ArmPlantConfig config) {
    ArmPlant plant(Ur5e(), config);
    JointState st = MakeState(6);
    Eigen::VectorXd trace(60);
    for (int k = 0; k < 10; ++k) {
      plant.Step((k + 1) * 1e-3);
      plant.Read(st);
      trace.segment(6 * k, 6) = st.position - plant.q();
    }
    return trace;
  };
  const Eigen::VectorXd a = run(noisy), b = run(noisy);
  EXPECT_EQ(a, b);
  EXPECT_GT(a.cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(a.cwiseAbs().maxCoeff(), 1e-3);
  noisy.seed = 8;
  EXPECT_NE(run(noisy), a);
}

TEST(ArmPlant, OneSampleCommandDelay) {
  ArmPlantConfig c = Frictionless();
  c.command_delay = true;
  c.enforce_effort_rate_limits = false;
  ArmPlant plant(Ur5e(), c);
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(6);
  tau(0) = 3.0;
  plant.CommandTorque(tau);
  plant.Step(1e-3);
  EXPECT_EQ(plant.applied_torque()(0), 0.0);
  plant.Step(2e-3);
  EXPECT_EQ(plant.applied_torque()(0), 3.0);
}

TEST(ArmPlant, InvalidConfigIsRejectedWithTheField) {
  ArmPlantConfig c;
  c.substeps = 0;
  std::string why;
  EXPECT_FALSE(c.IsValid(6, &why));
  EXPECT_EQ(why, "substeps: expected >= 1, got 0");
  c.substeps = 1;
  c.viscous = Eigen::VectorXd::Zero(3);
  EXPECT_FALSE(c.IsValid(6, &why));
  EXPECT_EQ(why, "viscous: expected 6 values, got 3");
  try {
    ArmPlant plant(Ur5e(), c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "ArmPlantConfig: viscous: expected 6 values, got 3");
  }
}

TEST(ArmPlant, StepReadAndCommandDoNotAllocate) {
  ArmPlantConfig c;
  c.encoder_noise = 1e-5;
  c.substeps = 2;
  ArmPlant plant(Panda(), c);
  JointState s = MakeState(7);
  Eigen::VectorXd tau = Eigen::VectorXd::Constant(7, 0.5);
  plant.Step(1e-3);  // warm up
  const long before = g_allocations.load();
  for (int k = 2; k < 100; ++k) {
    plant.AwaitNextCycle();
    plant.Read(s);
    plant.CommandTorque(tau);
  }
  EXPECT_NEAR(s.stamp_s, 0.099, 1e-12);
  plant.TriggerEStop(StopCategory::kCategory1);
  for (int k = 100; k < 200; ++k) plant.Step(k * 1e-3);
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(SimClock, AdvancesInExactNanoseconds) {
  SimClock clock;
  for (int i = 0; i < 100000; ++i) clock.AdvanceNs(1000000);
  EXPECT_EQ(clock.NowNs(), 100000000000LL);
  EXPECT_DOUBLE_EQ(clock.Now(), 100.0);
  clock.AdvanceNs(-5);
  EXPECT_DOUBLE_EQ(clock.Now(), 100.0);
}

}  // namespace
}  // namespace hcm::hw_sim
