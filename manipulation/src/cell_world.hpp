// The function's model of its cell (internal to manipulation/): the static solids, what the WS subsystem
// senses (an occupancy octree of its points and the boxes of its present PresenceInfo areas), the part the
// tool carries, and the watch over the path of the segment being executed.
//
// Frames: the static world and every CollisionWorld handed out are in the robot base frame; WS data arrive
// in sensor frames and are stored in the world frame (X_W_base places the base). Thread safety: OnWs may run
// on any thread (the WS stream's); the other calls are made on the worker thread; PathWatch::Advance and
// blocked() are lock-free and allocate nothing (they run inside the 1 kHz loop).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "hcm/interface/clock.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/interface/types.hpp"
#include "hcm/planning/collision_world.hpp"
#include "hcm/planning/sensed_occupancy.hpp"
#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::manipulation {

namespace hi = hcm::interface;

// A part held by the tool as planning and the dynamics see it.
struct CarriedPart {
  // The robot with the spheres covering the part's bounding box at the TCP; null when the type has no box
  // (the carry is planned as the bare robot's).
  std::shared_ptr<const robot::RobotModel> model;
  // A uniform box of the bounding box's size at its place in the grasp; mass 0 when the type has no mass.
  robot::Payload payload;
};

// The part of `box` (its model frame M, m) and `mass` (kg; ≤ 0: none) held with the TCP at X_MG.
// An empty box gives no carry model (and no payload: the inertia needs the box).
CarriedPart CarriedPartFor(const robot::RobotModel& model, const Eigen::AlignedBox3d& box, double mass,
                           const Eigen::Isometry3d& X_MG);

// A sphere checker for the bare arm and one for the arm with the carried part (made when the part changes),
// so that whatever the tool holds is checked with the arm, as the carry planner plans it.
class ArmCheckers {
 public:
  ArmCheckers(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled)
      : disabled_(disabled), bare_(model, disabled) {}
  // The bare arm's checker, or (with_part: a non-null CarriedPart::model) the arm with the part's.
  planning::SphereChecker& For(const std::shared_ptr<const robot::RobotModel>& with_part);

 private:
  std::vector<robot::LinkPair> disabled_;
  planning::SphereChecker bare_;
  std::shared_ptr<const robot::RobotModel> part_model_;
  std::unique_ptr<planning::SphereChecker> with_part_;
};

// The samples of the segment being executed, checked against each new sensed world: blocked() turns true
// once a sample not yet passed collides with a sensed obstacle (and stays so until the next Watch).
class PathWatch {
 public:
  PathWatch(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled);
  // Empty samples: no watch. `with_part` (CarriedPart::model while the tool holds a part): the samples are
  // checked with the part.
  void Watch(std::vector<Eigen::VectorXd> samples,
             std::shared_ptr<const robot::RobotModel> with_part = nullptr);
  void Clear() { Watch({}); }
  // Checks the samples not yet passed against `sensed` (base frame). The world is built by the caller
  // (CellWorld::CheckWatchedPath) from the first sample.
  template <typename SensedAt>
  void Check(SensedAt&& sensed_clear_of) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (samples_.empty() || blocked_.load(std::memory_order_acquire)) return;
    planning::SphereChecker& checker = checkers_.For(with_part_);
    const planning::CollisionWorld sensed = sensed_clear_of(samples_.front(), checker);
    if (sensed.primitives().empty()) return;
    checker.SetWorld(sensed);
    for (size_t i = progress_.load(std::memory_order_acquire); i < samples_.size(); ++i)
      if (!checker.IsValid(samples_[i])) {
        blocked_.store(true, std::memory_order_release);
        return;
      }
  }
  bool blocked() const { return blocked_.load(std::memory_order_acquire); }
  size_t progress() const {
    return progress_.load(std::memory_order_acquire);
  }  // index of the nearest sample
  // Moves the progress to the sample nearest q_ref (monotonic search forward within `samples`, the same
  // vector given to Watch; no allocation).
  void Advance(const std::vector<Eigen::VectorXd>& samples, const Eigen::VectorXd& q_ref);

 private:
  std::mutex mutex_;  // guards samples_, with_part_ and checkers_
  std::vector<Eigen::VectorXd> samples_;
  std::shared_ptr<const robot::RobotModel> with_part_;
  std::atomic<size_t> progress_{0};
  std::atomic<bool> blocked_{false};
  ArmCheckers checkers_;
};

class CellWorld {
 public:
  struct Options {
    double ws_voxel = 0.05;    // m, the occupancy octree's cell edge
    double ws_memory_s = 0.5;  // s on the clock a cell / a present area counts without new evidence
  };
  // `frames` and `clock` must outlive the world.
  CellWorld(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled,
            planning::CollisionWorld static_world_base, const Eigen::Isometry3d& X_W_base,
            const hi::FrameRegistry& frames, const hi::Clock& clock, Options options);

  // A WS message, placed on the function's clock at its arrival: points into the octree (one scan per
  // sensor frame, its origin the sensor), PresenceInfo areas as boxes; then the path watch is checked.
  // Items in unknown frames are counted in rejected().
  void OnWs(const hi::WsRecognitionResult& result);

  const planning::CollisionWorld& static_world() const { return static_world_; }
  // The sensed obstacles now (base frame): one box per occupied octree cell and per present area.
  planning::CollisionWorld Sensed();
  // The sensed obstacles without those the arm at q already touches (a cell is a box around a few points:
  // an arm stopped next to an obstacle may be inside one while clear of the obstacle itself). holding: the
  // arm with the carried part (carried().model).
  planning::CollisionWorld SensedClearOf(const Eigen::VectorXd& q, bool holding = false);
  // The static cell plus `sensed`.
  planning::CollisionWorld WithStatic(const planning::CollisionWorld& sensed) const;
  // Whether every 20 ms sample of `trajectory` is clear of `sensed` (holding: with the carried part).
  bool ClearOf(const planning::Trajectory& trajectory, const planning::CollisionWorld& sensed,
               bool holding = false);

  PathWatch& watch() { return watch_; }
  void CheckWatchedPath();

  // The carried part (set when a pick is planned for a grasp; CarriedPart{} when nothing is).
  void SetCarried(CarriedPart part) { carried_ = std::move(part); }
  const CarriedPart& carried() const { return carried_; }

  std::uint64_t rejected() const { return rejected_.load(); }

 private:
  planning::CollisionWorld SensedClearOfWith(const Eigen::VectorXd& q, planning::SphereChecker& checker);
  void OnPresence(const hi::PresenceInfo& presence, double stamp);

  const planning::CollisionWorld static_world_;
  const Eigen::Isometry3d X_W_base_;
  const hi::FrameRegistry& frames_;
  const hi::Clock& clock_;
  const Options options_;
  std::mutex ws_mutex_;
  planning::SensedOccupancy occupancy_;  // guarded by ws_mutex_
  // Present PresenceInfo areas (world boxes, by their corners) with the time last reported present; guarded
  // by ws_mutex_.
  std::map<std::array<double, 6>, std::pair<Eigen::AlignedBox3d, double>> presence_areas_;
  std::atomic<std::uint64_t> rejected_{0};
  ArmCheckers scratch_;  // the worker thread's (SensedClearOf, ClearOf)
  PathWatch watch_;
  CarriedPart carried_;
};

}  // namespace hcm::manipulation
