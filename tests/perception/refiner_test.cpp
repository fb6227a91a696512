// PoseRefiner: convergence from 5–10° / 5–10 mm off on partial, noisy views with outliers.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <iostream>

#include "hcm/geometry/primitives.hpp"
#include "hcm/geometry/random.hpp"
#include "hcm/geometry/ray.hpp"
#include "hcm/perception/pose_refiner.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::perception {
namespace {

Eigen::Isometry3d Perturb(geometry::Rng& rng, double deg, double mm) {
  Eigen::Vector3d axis(rng.Gaussian(), rng.Gaussian(), rng.Gaussian());
  Eigen::Vector3d dir(rng.Gaussian(), rng.Gaussian(), rng.Gaussian());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  X.translation() = dir.normalized() * mm * 1e-3;
  return X;
}

// ≥ 85 % of well-conditioned views (over all parts) converge to < 0.5 mm MSSD (measured 32 of 36 with Ceres);
// every part converges in most. Both solvers, on the same seeded views.
void ExpectConvergence(PoseRefinerConfig::Solver solver) {
  int total = 0, good = 0;
  PoseRefinerConfig cfg;
  cfg.solver = solver;
  const WorkpieceRegistry reg =
      LoadWorkpieceRegistryFile(std::string(HCM_SOURCE_DIR) + "/datasets/workpieces/parts.yaml");
  geometry::Rng rng(7);
  PoseRefiner refiner(cfg);
  for (auto id : reg.Ids()) {
    const WorkpieceModel& m = *reg.Find(id);
    const auto model = m.mesh.SampleSurface(3000, 1);
    refiner.SetModel(model.points, model.normals);
    int accepted = 0, per_part_good = 0;
    for (int trial = 0; accepted < 6 && trial < 60; ++trial) {
      // Ground truth: the part 0.6 m in front of the sensor, random orientation.
      Eigen::Isometry3d X_SM = Perturb(rng, 180.0 * rng.Uniform(), 0.0);
      X_SM.translation() = Eigen::Vector3d(0.02, -0.01, 0.6);
      // Scene: other samples, those the sensor sees (facing it and not self-occluded, by ray casting),
      // 0.3 mm noise, 10 % outliers.
      const auto s = m.mesh.SampleSurface(1500, 100 + trial);
      std::vector<Eigen::Vector3d> scene, normals;
      Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
      for (std::size_t i = 0; i < s.points.size(); ++i) {
        const Eigen::Vector3d p = X_SM * s.points[i];
        const Eigen::Vector3d n = X_SM.linear() * s.normals[i];
        if (n.dot(-p.normalized()) < 0.1) continue;
        const auto hit = geometry::IntersectRayMesh({Eigen::Vector3d::Zero(), p.normalized()}, m.mesh, X_SM);
        if (!hit || hit->t < p.norm() - 0.0005) continue;
        scene.push_back(p + 0.0003 * Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(), rng.Gaussian()));
        normals.push_back(n);
        scatter += n * n.transpose();
      }
      // A view that shows one flat face only leaves sliding along it unobservable by any surface-matching
      // refiner: keep views whose normals span 3-D (smallest eigenvalue of the normal scatter ≥ 5 %).
      if (Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter / scene.size()).eigenvalues()[0] < 0.05)
        continue;
      ++accepted;
      const std::size_t inliers = scene.size();
      for (std::size_t i = 0; i < inliers / 10; ++i) {
        scene.push_back(X_SM.translation() + 0.05 * Eigen::Vector3d(rng.Uniform() - 0.5, rng.Uniform() - 0.5,
                                                                    rng.Uniform() - 0.5));
        normals.push_back(Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(), rng.Gaussian()).normalized());
      }
      const Eigen::Isometry3d init = X_SM * Perturb(rng, 5 + 5 * rng.Uniform(), 5 + 5 * rng.Uniform());
      // Symmetric parts may legitimately converge to a symmetric pose: score symmetry-aware.
      const RefineResult r = refiner.Refine(scene, init, normals);
      const double mssd = Mssd(m, r.X_SM, X_SM);
      ++total;
      if (mssd < 0.0005) {
        ++good;
        EXPECT_GT(r.inlier_fraction, 0.6) << m.name;
      } else {
        std::cout << m.name << " trial " << trial << ": start MSSD " << 1e3 * Mssd(m, init, X_SM) << " mm -> "
                  << 1e3 * mssd << " mm (inliers " << r.inlier_fraction << ")\n";
      }
      per_part_good += mssd < 0.0005;
    }
    EXPECT_EQ(accepted, 6) << m.name;
    EXPECT_GE(per_part_good, 4) << m.name;
  }
  EXPECT_GE(good, 0.85 * total) << good << " of " << total;  // measured 32 of 36
  std::cout << "converged: " << good << " of " << total << "\n";
}

TEST(RefinerTest, ConvergesOnPartialNoisyViewsOfEveryPart) {
  ExpectConvergence(PoseRefinerConfig::Solver::kCeres);
}
TEST(RefinerTest, GaussNewtonConvergesOnTheSameViews) {
  ExpectConvergence(PoseRefinerConfig::Solver::kGaussNewton);
}

TEST(RefinerTest, RejectsBadUse) {
  PoseRefiner refiner;
  EXPECT_THROW(refiner.Refine({Eigen::Vector3d::Zero()}, Eigen::Isometry3d::Identity()), std::logic_error);
  EXPECT_THROW(refiner.SetModel({}, {}), std::invalid_argument);
  PoseRefinerConfig bad;
  bad.final_max_distance = 1.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("final_max_distance"), std::string::npos);
  EXPECT_THROW(PoseRefiner{bad}, std::invalid_argument);
  // Sharing the model of a refiner that has none.
  PoseRefiner other;
  try {
    refiner.ShareModel(other);
    ADD_FAILURE() << "ShareModel of a refiner without a model did not throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the other refiner has no model"), std::string::npos) << e.what();
  }
}

// A refiner sharing another's model (PoseRefiner::ShareModel) refines exactly as one given its own copy.
TEST(RefinerTest, SharedModelRefinesLikeAnOwnCopy) {
  const WorkpieceRegistry reg =
      LoadWorkpieceRegistryFile(std::string(HCM_SOURCE_DIR) + "/datasets/workpieces/parts.yaml");
  const WorkpieceModel& m = *reg.Find(reg.Ids().front());
  const auto model = m.mesh.SampleSurface(3000, 1);
  PoseRefinerConfig cfg;
  cfg.solver = PoseRefinerConfig::Solver::kGaussNewton;
  PoseRefiner owner(cfg), sharer(cfg), copy(cfg);
  owner.SetModel(model.points, model.normals);
  copy.SetModel(model.points, model.normals);
  sharer.ShareModel(owner);
  geometry::Rng rng(5);
  Eigen::Isometry3d X_SM = Perturb(rng, 40.0, 0.0);
  X_SM.translation() = Eigen::Vector3d(0.0, 0.01, 0.6);
  const auto s = m.mesh.SampleSurface(800, 9);
  std::vector<Eigen::Vector3d> scene;
  for (const auto& p : s.points) scene.push_back(X_SM * p);
  const Eigen::Isometry3d init = X_SM * Perturb(rng, 6.0, 6.0);
  const RefineResult a = sharer.Refine(scene, init), b = copy.Refine(scene, init);
  EXPECT_TRUE(a.X_SM.isApprox(b.X_SM, 0.0));
  EXPECT_EQ(a.inlier_fraction, b.inlier_fraction);
  EXPECT_LT(Mssd(m, a.X_SM, X_SM), 0.0005);
}

}  // namespace
}  // namespace hcm::perception
