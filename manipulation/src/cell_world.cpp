#include "cell_world.hpp"

#include <string>

#include "hcm/robot/collision.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {

CarriedPart CarriedPartFor(const robot::RobotModel& model, const Eigen::AlignedBox3d& box, double mass,
                           const Eigen::Isometry3d& X_MG) {
  CarriedPart part;
  if (box.isEmpty()) return part;
  if (mass > 0) {
    // A uniform box of the part's bounding box, its centre where the grasp puts it.
    const Eigen::Isometry3d X_tcp_M = X_MG.inverse();
    const Eigen::Vector3d e = box.sizes();
    const Eigen::Vector3d diagonal =
        mass / 12.0 *
        Eigen::Vector3d(e.y() * e.y() + e.z() * e.z(), e.x() * e.x() + e.z() * e.z(),
                        e.x() * e.x() + e.y() * e.y());
    part.payload.mass = mass;
    part.payload.com_in_tcp = X_tcp_M * box.center();
    part.payload.inertia_about_com = X_tcp_M.linear() * diagonal.asDiagonal() * X_tcp_M.linear().transpose();
  }
  robot::CollisionShape shape;
  shape.type = robot::ShapeType::kBox;
  shape.box_size = box.sizes();
  shape.X_link_shape = model.X_tip_tcp() * X_MG.inverse() * Eigen::Translation3d(box.center());
  part.model = std::make_shared<const robot::RobotModel>(
      model.WithLinkSpheres(model.tip_link_index(), robot::SpheresCovering(shape)));
  return part;
}

planning::SphereChecker& ArmCheckers::For(const std::shared_ptr<const robot::RobotModel>& with_part) {
  if (!with_part) return bare_;
  if (with_part != part_model_) {
    with_part_ = std::make_unique<planning::SphereChecker>(*with_part, disabled_);
    part_model_ = with_part;
  }
  return *with_part_;
}

PathWatch::PathWatch(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled)
    : checkers_(model, disabled) {}

void PathWatch::Watch(std::vector<Eigen::VectorXd> samples,
                      std::shared_ptr<const robot::RobotModel> with_part) {
  std::lock_guard<std::mutex> lock(mutex_);
  samples_ = std::move(samples);
  with_part_ = std::move(with_part);
  if (!samples_.empty()) checkers_.For(with_part_);  // made here, on the worker thread, not in Check
  progress_.store(0, std::memory_order_release);
  blocked_.store(false, std::memory_order_release);
}

void PathWatch::Advance(const std::vector<Eigen::VectorXd>& samples, const Eigen::VectorXd& q_ref) {
  size_t progress = progress_.load(std::memory_order_relaxed);
  if (progress >= samples.size()) return;
  double best = (samples[progress] - q_ref).squaredNorm();
  for (size_t i = progress + 1; i < samples.size(); ++i) {
    const double d = (samples[i] - q_ref).squaredNorm();
    if (d > best) break;
    best = d;
    progress = i;
  }
  progress_.store(progress, std::memory_order_release);
}

CellWorld::CellWorld(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled,
                     planning::CollisionWorld static_world_base, const Eigen::Isometry3d& X_W_base,
                     const hi::FrameRegistry& frames, const hi::Clock& clock, Options options)
    : static_world_(std::move(static_world_base)),
      X_W_base_(X_W_base),
      frames_(frames),
      clock_(clock),
      options_(options),
      occupancy_(planning::SensedOccupancyOptions{options.ws_voxel, options.ws_memory_s}),
      scratch_(model, disabled),
      watch_(model, disabled) {}

void CellWorld::OnWs(const hi::WsRecognitionResult& result) {
  const double stamp = clock_.Now();
  std::map<hi::FrameId, std::vector<Eigen::Vector3d>> scans;
  for (const hi::HumanObstacleInfo& item : result.items) {
    if (const auto* presence = std::get_if<hi::PresenceInfo>(&item)) {
      OnPresence(*presence, stamp);
      continue;
    }
    const auto* point = std::get_if<hi::PointInfo>(&item);
    if (!point) continue;
    try {
      const hi::FrameId id = frames_.Resolve(point->position.frame_id, hi::FrameKind::kSensor);
      const Eigen::Vector3d p = frames_.WorldFromFrame(id) * frames_.ToVector(id, point->position.position);
      if (p.allFinite()) scans[id].push_back(p);
    } catch (const std::exception&) {
      ++rejected_;  // a point in an unknown frame: ignored, counted
    }
  }
  {
    std::lock_guard<std::mutex> lock(ws_mutex_);
    for (const auto& [id, points] : scans)
      occupancy_.Insert(points, frames_.WorldFromFrame(id).translation(), stamp);
  }
  CheckWatchedPath();
}

// A PresenceInfo (spec §2.4.2): a present area is an occupied volume (its world box) until the same area is
// reported free or ws_memory_s passes without it being reported present again.
void CellWorld::OnPresence(const hi::PresenceInfo& presence, double stamp) {
  Eigen::AlignedBox3d box;
  try {
    box = hi::AreaWorldBox(frames_, presence.area);
  } catch (const std::exception&) {
    ++rejected_;  // an area in an unknown frame: ignored, counted
    return;
  }
  if (!box.min().allFinite() || !box.max().allFinite() || !(box.sizes().minCoeff() > 0)) {
    ++rejected_;
    return;
  }
  const std::array<double, 6> key = {box.min().x(), box.min().y(), box.min().z(),
                                     box.max().x(), box.max().y(), box.max().z()};
  std::lock_guard<std::mutex> lock(ws_mutex_);
  if (presence.present)
    presence_areas_[key] = {box, stamp};
  else
    presence_areas_.erase(key);
}

planning::CollisionWorld CellWorld::Sensed() {
  const double now = clock_.Now();
  const Eigen::Isometry3d X_base_W = X_W_base_.inverse();
  std::lock_guard<std::mutex> lock(ws_mutex_);
  planning::CollisionWorld world = occupancy_.Obstacles(now, X_base_W);
  std::erase_if(presence_areas_,
                [&](const auto& entry) { return now - entry.second.second > options_.ws_memory_s; });
  int n = 0;
  for (const auto& [key, area] : presence_areas_) {
    Eigen::Isometry3d X_W_box = Eigen::Isometry3d::Identity();
    X_W_box.translation() = area.first.center();
    world.Add(planning::Primitive::Box("ws-presence" + std::to_string(++n), X_base_W * X_W_box,
                                       area.first.sizes()));
  }
  return world;
}

planning::CollisionWorld CellWorld::SensedClearOfWith(const Eigen::VectorXd& q,
                                                      planning::SphereChecker& checker) {
  const planning::CollisionWorld all = Sensed();
  planning::CollisionWorld out;
  for (const planning::Primitive& p : all.primitives()) {
    planning::CollisionWorld one;
    one.Add(p);
    checker.SetWorld(one);
    if (checker.IsValid(q)) out.Add(p);
  }
  return out;
}

planning::CollisionWorld CellWorld::SensedClearOf(const Eigen::VectorXd& q, bool holding) {
  return SensedClearOfWith(q, scratch_.For(holding ? carried_.model : nullptr));
}

planning::CollisionWorld CellWorld::WithStatic(const planning::CollisionWorld& sensed) const {
  planning::CollisionWorld world = static_world_;
  for (const planning::Primitive& p : sensed.primitives()) world.Add(p);
  return world;
}

bool CellWorld::ClearOf(const planning::Trajectory& trajectory, const planning::CollisionWorld& sensed,
                        bool holding) {
  planning::SphereChecker& checker = scratch_.For(holding ? carried_.model : nullptr);
  checker.SetWorld(sensed);
  Eigen::VectorXd q(checker.dof());
  for (double t = 0.0; t <= trajectory.duration(); t += 0.02) {
    trajectory.Evaluate(t, &q, nullptr, nullptr, nullptr);
    if (!checker.IsValid(q)) return false;
  }
  return true;
}

// The remaining path of the segment being executed against the newest WS data, on the thread that delivers
// WS messages: the 1 kHz loop only reads blocked() (and advances the progress), so building the sensed
// world and checking the path never allocate or block inside it.
void CellWorld::CheckWatchedPath() {
  watch_.Check([this](const Eigen::VectorXd& q, planning::SphereChecker& checker) {
    return SensedClearOfWith(q, checker);
  });
}

}  // namespace hcm::manipulation
