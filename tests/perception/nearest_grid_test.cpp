// NearestGrid (perception/src/nearest_grid.hpp): the voxel lookup must give the brute-force nearest point
// for queries on, near and far from the points, inside and outside the band, with and without a limit.
#include "../../perception/src/nearest_grid.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

namespace hcm::perception::internal {
namespace {

// Samples on the surface of a 60 × 30 × 10 mm box (a part-sized, flat-faced point set).
std::vector<Eigen::Vector3d> BoxSurface(int n, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> face(0, 5);
  const Eigen::Vector3d half(0.030, 0.015, 0.005);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d p(u(*rng), u(*rng), u(*rng));
    const int f = face(*rng);
    p[f / 2] = f % 2 ? 1.0 : -1.0;
    pts.push_back(p.cwiseProduct(half));
  }
  return pts;
}

// Brute force: the nearest point with squared distance < max_d2, or -1.
int BruteNearest(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& q, double max_d2) {
  int best = -1;
  for (int i = 0; i < static_cast<int>(pts.size()); ++i) {
    const double d2 = (pts[i] - q).squaredNorm();
    if (d2 < max_d2) max_d2 = d2, best = i;
  }
  return best;
}

TEST(NearestGridTest, MatchesBruteForceNearAndFar) {
  std::mt19937 rng(7);
  const auto pts = BoxSurface(3000, &rng);
  NearestGrid grid;
  grid.Build(&pts);
  EXPECT_GT(grid.list_cells(), 0);
  EXPECT_GT(grid.band(), 0.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0, found = 0;
  for (const double spread : {0.001, 0.005, 0.02, 0.06}) {
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d q = pts[i % pts.size()] + spread * Eigen::Vector3d(u(rng), u(rng), u(rng));
      for (const double max_d : {0.002, 0.008, 0.03, std::numeric_limits<double>::infinity()}) {
        const double max_d2 = max_d * max_d;
        const int want = BruteNearest(pts, q, max_d2);
        const int got = grid.Nearest(q, max_d2);
        ASSERT_EQ(got, want) << "query " << q.transpose() << " limit " << max_d;
        ++checked, found += got >= 0;
      }
    }
  }
  EXPECT_EQ(checked, 32000);
  EXPECT_GT(found, 16000);  // most queries have an answer: the test is not all "-1 == -1"
}

TEST(NearestGridTest, ExplicitCellAndTinyListsFallBackToTheTree) {
  std::mt19937 rng(11);
  const auto pts = BoxSurface(1500, &rng);
  NearestGrid grid;
  grid.Build(&pts, 0.004, 0.006, 4);  // coarse cells, short lists: many cells ask the tree
  EXPECT_GT(grid.tree_cells(), 0);
  std::uniform_real_distribution<double> u(-0.04, 0.04);
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    for (const double max_d2 : {1e-6, 4e-5, 1.0})
      ASSERT_EQ(grid.Nearest(q, max_d2), BruteNearest(pts, q, max_d2));
  }
}

TEST(NearestGridTest, BadArgumentsSayWhatIsWrong) {
  NearestGrid grid;
  std::vector<Eigen::Vector3d> none;
  std::vector<Eigen::Vector3d> one{Eigen::Vector3d::Zero()};
  auto message = [&](auto f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  EXPECT_NE(message([&] { grid.Build(&none); }).find("no points"), std::string::npos);
  EXPECT_NE(message([&] { grid.Build(&one, 0.0, 0.01); }).find("cell must be finite and > 0"),
            std::string::npos);
  EXPECT_NE(message([&] { grid.Build(&one, 0.001, -1.0); }).find("band must be finite and >= 0"),
            std::string::npos);
  // One point: every query's nearest is that point (or none beyond the limit).
  grid.Build(&one);
  EXPECT_EQ(grid.Nearest(Eigen::Vector3d(0.001, 0, 0)), 0);
  EXPECT_EQ(grid.Nearest(Eigen::Vector3d(1.0, 0, 0)), 0);
  EXPECT_EQ(grid.Nearest(Eigen::Vector3d(1.0, 0, 0), 0.25), -1);
}

}  // namespace
}  // namespace hcm::perception::internal
