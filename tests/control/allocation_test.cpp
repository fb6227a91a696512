// Zero heap allocations in the control loop's steady state: ArmController::Tick (arbiter + follower +
// supervision + computed torque) under category changes, stops and resumes. Counts allocations with a
// replaced global operator new/delete (this file only).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "closed_loop.hpp"
#include "hcm/control/arm_controller.hpp"

// GCC pairs the inlined std::free below with the replaced operator new and warns; the pairing is correct
// (both ends of this file use malloc/free).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, std::align_val_t align) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(align);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t align) { return operator new(size, align); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace hcm::control {
namespace {

using testing::Plant;
using testing::RobotPath;
using testing::TestPath;

class Allocations : public ::testing::TestWithParam<std::string> {};

TEST_P(Allocations, NoneInSteadyStateTicks) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath(GetParam()));
  const auto path = TestPath(GetParam(), 4.0);
  ArmController controller(model, ControllerConfig{});
  Plant plant(model, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  // Preallocated measurement buffers; the plant integrates outside the counted region.
  Eigen::VectorXd q = plant.q, qd = plant.qd, tau(model.dof());
  long ticks = 0, faults = 0;
  long allocations = 0;
  for (int i = 1; i < 12000; ++i) {
    const double t = i * 1e-3;
    AreaCategory c = AreaCategory::kSafe;
    if (t > 2.0 && t < 2.5) c = AreaCategory::kCaution;
    if (t >= 2.5 && t < 3.0) c = AreaCategory::kWarning;
    if (t >= 3.0 && t < 3.5) c = AreaCategory::kDanger;
    q = plant.q;
    qd = plant.qd;
    g_allocations = 0;
    g_counting = true;
    if (i % 10 == 0 && (t < 4.0 || t > 4.3)) controller.OnSurroundingReport(c, t);  // silent 4.0-4.3 s
    const TickOutput& out = controller.Tick(q, qd, t);
    tau = out.tau;
    g_counting = false;
    allocations += g_allocations;
    if (controller.fault().active()) ++faults;
    ++ticks;
    plant.Step(tau, 1e-3);
  }
  EXPECT_EQ(allocations, 0) << "over " << ticks << " ticks";
  EXPECT_EQ(faults, 0);
  EXPECT_TRUE(controller.reference().finished);
  // The counter works: a heap allocation in the counted region is seen.
  g_allocations = 0;
  g_counting = true;
  std::vector<double>* v = new std::vector<double>(100);
  g_counting = false;
  delete v;
  EXPECT_GE(g_allocations.load(), 2);
}

TEST_P(Allocations, NoneWhenAFaultIsRaised) {
  const robot::RobotModel nominal = robot::RobotModel::FromUrdfFile(RobotPath(GetParam()));
  const robot::RobotModel truth = nominal.WithScaledInertials(3.0);
  const auto path = TestPath(GetParam(), 4.0);
  ControllerConfig config;
  config.supervision.position_error_limit = 0.005;
  ArmController controller(nominal, config);
  Plant plant(truth, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  Eigen::VectorXd q = plant.q, qd = plant.qd, tau(nominal.dof());
  long allocations = 0;
  for (int i = 1; i < 3000; ++i) {
    const double t = i * 1e-3;
    q = plant.q;
    qd = plant.qd;
    g_allocations = 0;
    g_counting = true;
    if (i % 10 == 0) controller.OnSurroundingReport(AreaCategory::kSafe, t);
    tau = controller.Tick(q, qd, t).tau;
    g_counting = false;
    allocations += g_allocations;
    plant.Step(tau, 1e-3);
  }
  EXPECT_TRUE(controller.fault().active());
  EXPECT_EQ(allocations, 0);
}

INSTANTIATE_TEST_SUITE_P(Robots, Allocations, ::testing::Values("ur5e", "panda"));

}  // namespace
}  // namespace hcm::control
