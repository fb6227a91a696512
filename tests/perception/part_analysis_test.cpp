// Part analysis from the mesh: the symmetries found agree with the hand-written ones of the shipped parts,
// generated grasps pass the grasp check and sit where one would put them, and the check rejects bad grasps.
#include "hcm/perception/part_analysis.hpp"

#include <gtest/gtest.h>

#include "hcm/geometry/primitives.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::perception {
namespace {

const char* kParts = HCM_SOURCE_DIR "/datasets/workpieces/parts.yaml";

// Largest vertex displacement between the model under X and its nearest transform of `set`.
double Distance(const WorkpieceModel& m, const Eigen::Isometry3d& X,
                const std::vector<Eigen::Isometry3d>& set) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& Y : set) {
    double worst = 0;
    for (const auto& v : m.mesh.vertices()) worst = std::max(worst, (X * v - Y * v).norm());
    best = std::min(best, worst);
  }
  return best;
}

TEST(PartAnalysis, FindsTheShippedPartsSymmetries) {
  const WorkpieceRegistry reg = LoadWorkpieceRegistryFile(kParts);
  for (std::uint64_t id : reg.Ids()) {
    const WorkpieceModel& given = *reg.Find(id);
    const PartSurface surface(given.mesh);
    const FoundSymmetries found = FindSymmetries(surface, given.diameter);
    WorkpieceModel m = given;
    m.symmetries_discrete = found.discrete;
    m.symmetries_continuous = found.continuous;
    // Continuous axes in 1° steps on the side compared against (a flip about another perpendicular axis is
    // the same set of transforms, at other angles).
    const std::vector<Eigen::Isometry3d> a = given.SymmetryTransforms(12), b = m.SymmetryTransforms(12);
    const std::vector<Eigen::Isometry3d> a_fine = given.SymmetryTransforms(360),
                                         b_fine = m.SymmetryTransforms(360);
    EXPECT_EQ(given.symmetries_continuous.size(), found.continuous.size()) << given.name;
    EXPECT_EQ(a.size(), b.size()) << given.name;
    for (const auto& X : a)
      EXPECT_LT(Distance(given, X, b_fine), 0.002) << given.name << " lacks a given symmetry";
    for (const auto& X : b)
      EXPECT_LT(Distance(given, X, a_fine), 0.002) << given.name << " found a false symmetry";
  }
}

TEST(PartAnalysis, GeneratedVacuumGraspsOfABoxAreItsFaceCentres) {
  const geometry::TriangleMesh box = geometry::MakeBox({0.06, 0.04, 0.025});
  const PartSurface surface(box);
  EndEffectorGeometry ee;
  const std::vector<VacuumGrasp> grasps = GenerateVacuumGrasps(surface, ee);
  ASSERT_GE(grasps.size(), 6u);
  // The first six (nearest the centre of mass) are one per face, near its centre.
  for (int k = 0; k < 6; ++k) {
    const VacuumGrasp& g = grasps[k];
    const Eigen::Vector3d half(0.03, 0.02, 0.0125);
    int axis = 0;
    g.normal.cwiseAbs().maxCoeff(&axis);
    EXPECT_GT(std::abs(g.normal[axis]), 0.99);
    EXPECT_NEAR(std::abs(g.point[axis]), half[axis], 1e-3);
    EXPECT_LT((g.point - g.point[axis] * Eigen::Vector3d::Unit(axis)).norm(), 0.006) << g.point.transpose();
    std::string why;
    EXPECT_TRUE(CheckVacuumGrasp(surface, ee, g, &why)) << why;
  }
}

TEST(PartAnalysis, NoVacuumGraspOnAPinThinnerThanTheCup) {
  const PartSurface surface(geometry::MakeCylinder(0.004, 0.07, 48));
  EndEffectorGeometry ee;  // cup radius 8 mm: no flat patch of that size on a 4 mm rod
  for (const VacuumGrasp& g : GenerateVacuumGrasps(surface, ee))
    EXPECT_GT(std::abs(g.normal.z()), 0.99) << "only the end faces could hold the cup";
}

TEST(PartAnalysis, GeneratedJawGraspsAreAntipodalAndWithinTheStroke) {
  const PartSurface surface(geometry::MakeCylinder(0.008, 0.07, 48));
  EndEffectorGeometry ee;
  const std::vector<ParallelJawGrasp> grasps = GenerateJawGrasps(surface, ee);
  ASSERT_FALSE(grasps.empty());
  for (const ParallelJawGrasp& g : grasps) {
    EXPECT_LE(g.width + ee.opening_margin, ee.max_opening + 1e-9);
    EXPECT_NEAR(std::abs(g.closing_axis.dot(g.approach)), 0.0, 1e-9);
    std::string why;
    EXPECT_TRUE(CheckJawGrasp(surface, ee, g, &why)) << why;
  }
  // Across the rod (16 mm) is the grasp nearest the centre of mass.
  EXPECT_NEAR(grasps.front().width, 0.016, 0.001);
  EXPECT_LT(grasps.front().center.norm(), 0.004);
  // A 100 mm block does not fit an 80 mm stroke across its length.
  const PartSurface block(geometry::MakeBox({0.1, 0.09, 0.085}));
  EXPECT_TRUE(GenerateJawGrasps(block, ee).empty());
}

TEST(PartAnalysis, TheCheckNamesWhatIsWrong) {
  const PartSurface surface(geometry::MakeBox({0.06, 0.04, 0.025}));
  EndEffectorGeometry ee;
  std::string why;
  EXPECT_FALSE(CheckVacuumGrasp(surface, ee, {{0, 0, 0.03}, {0, 0, 1}}, &why));
  EXPECT_EQ(why, "the contact point is 17.5 mm from the part's surface");
  EXPECT_FALSE(CheckVacuumGrasp(surface, ee, {{0, 0, 0.0125}, {1, 0, 0}}, &why));
  EXPECT_EQ(why, "the contact point's normal is 90° off the surface normal there");
  ParallelJawGrasp wide;
  wide.center = Eigen::Vector3d::Zero();
  wide.closing_axis = Eigen::Vector3d::UnitX();
  wide.approach = -Eigen::Vector3d::UnitZ();
  wide.width = 0.075;
  EXPECT_FALSE(CheckJawGrasp(surface, ee, wide, &why));
  EXPECT_EQ(why, "width 75 mm plus the opening margin 10 mm exceeds the jaw's stroke 80 mm");
}

}  // namespace
}  // namespace hcm::perception
