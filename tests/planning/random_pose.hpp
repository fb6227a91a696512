// Test helper shared by the planning tests: a random rigid pose.
#pragma once

#include <Eigen/Geometry>
#include <random>

namespace hcm::planning::test {

// A random rotation (a normalised quaternion of uniform components; not uniform on SO(3)) and a translation
// in [-0.3, 0.3]^3 m.
inline Eigen::Isometry3d RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 0.3;
  return X;
}

}  // namespace hcm::planning::test
