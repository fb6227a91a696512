// Segmentation (perception/src/segmentation.hpp): LargestClusterBox must give the bounding box of the
// largest component that EuclideanClusters finds (the k-d tree version, an independent implementation).
#include "../../perception/src/segmentation.hpp"

#include <gtest/gtest.h>

#include <random>

namespace hcm::perception::internal {
namespace {

TEST(SegmentationTest, LargestClusterBoxIsTheLargestEuclideanCluster) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    // Blobs of random size and spread: some touch, some are apart, plus loose points.
    std::vector<Eigen::Vector3d> pts;
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_int_distribution<int> count(20, 400);
    for (int b = 0; b < 6; ++b) {
      const Eigen::Vector3d c(0.1 * u(rng), 0.1 * u(rng), 0.02 * u(rng));
      const double spread = 0.005 + 0.02 * (0.5 + 0.5 * u(rng));
      for (int i = count(rng); i > 0; --i)
        pts.push_back(c + spread * Eigen::Vector3d(u(rng), u(rng), 0.2 * u(rng)));
    }
    for (int i = 0; i < 50; ++i) pts.emplace_back(0.15 * u(rng), 0.15 * u(rng), 0.05 * u(rng));
    const double tol = 0.004;
    const auto clusters = EuclideanClusters(pts, tol, 1);
    ASSERT_FALSE(clusters.empty());
    Eigen::AlignedBox3d want;
    for (int i : clusters.front()) want.extend(pts[i]);
    // A tie in size would make "the largest" ambiguous: the random blobs never tie here.
    if (clusters.size() > 1) {
      ASSERT_GT(clusters[0].size(), clusters[1].size());
    }
    const Eigen::AlignedBox3d got = LargestClusterBox(pts, tol);
    EXPECT_TRUE(got.min().isApprox(want.min(), 0) && got.max().isApprox(want.max(), 0))
        << "trial " << trial << ": " << got.min().transpose() << " / " << want.min().transpose();
  }
}

TEST(SegmentationTest, LargestClusterBoxOfNothingIsEmpty) {
  EXPECT_TRUE(LargestClusterBox({}, 0.01).isEmpty());
  const Eigen::AlignedBox3d one = LargestClusterBox({Eigen::Vector3d(1, 2, 3)}, 0.01);
  EXPECT_EQ(one.min(), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(one.max(), Eigen::Vector3d(1, 2, 3));
}

}  // namespace
}  // namespace hcm::perception::internal
