// Physics settling of part piles with Bullet (libbullet-dev), so that filled bins look like real piles:
// parts tilted against each other and the walls instead of the flat drop placement of Scene::FillContainer.
//
// FillContainerSettled drops `count` new parts of a type into a container from seeded random poses above
// it (random orientation, staggered heights) and simulates rigid-body dynamics (gravity −z, friction,
// no restitution) until every new part is at rest or `max_duration_s` passes; the new parts are added to
// the scene at their final poses. Collision shapes: static scene solids as boxes/cylinders, parts as the
// convex hull of their mesh (holes of washers/nuts are filled: a documented approximation) with a small
// margin (0.5 mm). Parts already in the scene take part as static obstacles. The result is deterministic
// for a given scene, seed and options on one build (Bullet, single-threaded).
//
// When hw_sim is built without Bullet, PhysicsSettlingAvailable() is false and FillContainerSettled
// throws std::runtime_error saying so.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcm/hw_sim/scene.hpp"

namespace hcm::hw_sim {

struct SettleOptions {
  double step_s = 1.0 / 480.0;  // integration step (> 0)
  double max_duration_s = 3.0;  // (> 0)
  double rest_speed = 0.01;     // m/s and rad/s below which a part counts as at rest
  double friction = 0.6;
  double drop_gap = 0.03;  // vertical spacing between the drop heights of consecutive parts, m
};

struct SettleReport {
  double simulated_s = 0.0;
  bool all_at_rest = false;
  std::vector<int> ids;  // the new parts, in drop order
};

bool PhysicsSettlingAvailable();

// Throws std::invalid_argument for an unknown container/type, std::runtime_error without Bullet.
SettleReport FillContainerSettled(Scene& scene, const std::string& container, interface::WorkpieceTypeId type,
                                  int count, std::uint64_t seed, const SettleOptions& options = {});

}  // namespace hcm::hw_sim
