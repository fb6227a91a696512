// SimCell: the whole in-process simulated cell, wired the way an integrator wires a real one.
//
//   hw_sim::World (the cell: arm, gripper, parts, cameras, people, safety sensors)
//     ├─ bin camera ──► perception::WorkDetectionService      (WorkDetection port)
//     ├─ tray camera ─► perception::DischargeDetectionService (DischargeDetection port)
//     ├─ surrounding sensor (SurroundingMonitor port), WS sensor (WsRecognition port)
//     └─ arm plant (ArmHardware port), gripper (Gripper port), simulated clock
//   manipulation::PickPlaceRunner (the §2.3 work) inside manipulation::CommandIntake (the function)
//   ResultInbox: the upper application's side (keeps every work result)
//
// The function's knowledge of the cell (its robot model, base pose and the known static solids) comes from
// the cell description, as an integrator's CAD would; the true part poses come only through the detectors.
// Threading: the function's worker thread steps the world (through AwaitNextCycle); read the world from
// another thread only while the function is idle (after WaitIdle()).
#pragma once

#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "hcm/hw_sim/cell_config.hpp"
#include "hcm/hw_sim/world.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/manipulation/command_intake.hpp"
#include "hcm/manipulation/pick_place_runner.hpp"
#include "hcm/planning/collision_world.hpp"
#include "hcm/planning/sphere_checker.hpp"
#include "hcm/robot/data.hpp"

namespace hcm::apps {

namespace hi = hcm::interface;

// The upper application's inbox: every work result, in arrival order.
class ResultInbox final : public hi::UpperApplication {
 public:
  void SendWorkResult(const hi::WorkResult& result) override;
  std::vector<hi::WorkResult> results() const;
  // Blocks until at least n results arrived or timeout_s (wall) passed; returns whether they did.
  bool WaitFor(size_t n, double timeout_s) const;

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  std::vector<hi::WorkResult> results_;
};

struct SimCellOptions {
  bool with_discharge_detection = true;  // the optional subsystems, present by default
  bool with_surrounding = true;
  bool with_ws = true;
  bool realtime = false;  // pace the simulation to the wall clock
  manipulation::PickPlaceConfig function;
  hw_sim::WorldOptions world;
  // Neighbours from elsewhere (e.g. remote subsystems over gRPC, `hcm serve`): when set, the function uses
  // this port instead of the cell's own (and the cell's own detection is not built). Must outlive the cell.
  hi::WorkDetection* work_detection = nullptr;
  hi::DischargeDetection* discharge_detection = nullptr;
  hi::SurroundingMonitor* surrounding = nullptr;
  hi::WsRecognition* ws = nullptr;
  hi::UpperApplication* upper = nullptr;  // the work results go here instead of inbox()
  // When the world is stepped on another thread than the detections' callers: the cameras lock this
  // around each capture (the stepping thread must hold it around each step).
  std::mutex* capture_mutex = nullptr;
};

class SimCell {
 public:
  // Throws hw_sim::CellConfigError / std::invalid_argument for an unusable cell (message says why).
  explicit SimCell(const hw_sim::CellConfig& cell, SimCellOptions options = {});
  ~SimCell();

  hw_sim::World& world();
  manipulation::CommandIntake& function();
  manipulation::PickPlaceRunner& runner();
  ResultInbox& inbox();
  const hi::FrameRegistry& frames() const;
  // The cell's own detections on its cameras (nullptr when replaced through the options or absent).
  hi::WorkDetection* own_work_detection();
  hi::DischargeDetection* own_discharge_detection();

  // A work command for `type`: the first bin's interior as the work area; the first tray's interior as the
  // discharge candidate area (with_candidate_area) and/or the tray's centre as the discharge pose.
  hi::WorkCommand Command(hi::CommandId id, hi::WorkpieceTypeId type, bool with_candidate_area = true,
                          bool with_discharge_pose = true) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The known static cell (table with a hole for the robot's mount, containers, known obstacles) in the
// robot base frame: what the function plans against before anything is sensed.
planning::CollisionWorld KnownStaticWorld(const hw_sim::World& world);

// The arm against the true cell, for tests and the demo (call on the thread that steps the world): static
// solids, active unknown obstacles and the parts (each as its oriented bounding box shrunk by 1 mm a side),
// except the part held and the part the TCP is touching (within 1 cm of its world box: the cup presses on it
// by design).
class TruthCollisionCheck {
 public:
  explicit TruthCollisionCheck(hw_sim::World& world);
  bool Collides(const Eigen::VectorXd& q);
  // The worst pair of the last Collides() call, in words (see planning::DescribeCollision).
  std::string Describe(const Eigen::VectorXd& q) const;

 private:
  void Rebuild(const std::set<int>& excluded);
  hw_sim::World& world_;
  planning::SphereChecker checker_;
  robot::RobotData data_;
  std::set<int> excluded_;
  size_t obstacles_ = 0, parts_ = 0;
  bool first_ = true;
};

}  // namespace hcm::apps
