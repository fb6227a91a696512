#include "hcm/interface/frames.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace hcm::interface {
namespace {

constexpr double kTol = 1e-12;

FrameRegistry CellFrames() {
  return FrameRegistry::FromYamlFile(HCM_SOURCE_DIR "/datasets/interface/frames.yaml");
}

Eigen::Quaterniond RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

double AngleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) { return a.angularDistance(b); }

TEST(FrameRegistry, DefaultIsOneWorldFrameInMetresAndQuaternions) {
  const FrameRegistry frames = FrameRegistry::Default();
  EXPECT_EQ(frames.Ids(), std::vector<FrameId>{0});
  EXPECT_EQ(frames.DefaultFor(FrameKind::kWorld), 0u);
  EXPECT_EQ(frames.DefaultFor(FrameKind::kSensor), 0u);
  WorldPose pose{std::nullopt, {0.1, 0.2, 0.3}, {0, 0, 0, 1}};
  const Eigen::Isometry3d X = frames.ToIsometry(pose);
  EXPECT_TRUE(X.translation().isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  EXPECT_TRUE(X.linear().isIdentity(kTol));
}

TEST(FrameRegistry, LoadsTheCellFramesWithParentsAndDefaults) {
  const FrameRegistry frames = CellFrames();
  EXPECT_EQ(frames.Ids(), (std::vector<FrameId>{0, 1, 10, 11, 100}));
  EXPECT_EQ(frames.DefaultFor(FrameKind::kSensor), 10u);
  EXPECT_EQ(frames.Get(10).name, "bin_camera");
  EXPECT_EQ(frames.Get(1).position, PositionRepresentation::kCartesianMillimetres);
  const Eigen::Isometry3d X_W_cam = frames.WorldFromFrame(10);
  EXPECT_TRUE(X_W_cam.translation().isApprox(Eigen::Vector3d(0.5, 0.0, 1.2)));
  // [1, 0, 0, 0] is a half turn about x: the camera's z axis points down.
  EXPECT_TRUE((X_W_cam.linear() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitZ()));
}

TEST(FrameRegistry, MillimetresAndDegreesConvertExactly) {
  const FrameRegistry frames = CellFrames();
  WorldPose in_mm{1, {100.0, -250.0, 12.5}, {90.0, 0.0, 0.0}};
  const Eigen::Isometry3d X = frames.ToIsometry(in_mm);
  EXPECT_NEAR((X.translation() - Eigen::Vector3d(0.1, -0.25, 0.0125)).norm(), 0.0, kTol);
  EXPECT_NEAR((X.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 0.0, kTol);
  const WorldPose back = frames.FromIsometry<FrameKind::kWorld>(X, 1);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back.position[i], in_mm.position[i], 1e-9);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back.orientation[i], in_mm.orientation[i], 1e-9);
}

TEST(FrameRegistry, EveryOrientationRepresentationRoundTripsRandomRotations) {
  std::mt19937 rng(7);
  FrameRegistry frames = FrameRegistry::Default();
  const OrientationRepresentation reps[] = {
      OrientationRepresentation::kQuaternionXyzw, OrientationRepresentation::kEulerZyxRadians,
      OrientationRepresentation::kEulerZyxDegrees, OrientationRepresentation::kRotationVector};
  FrameId id = 1;
  for (auto rep : reps) {
    FrameDefinition def;
    def.id = id;
    def.name = std::string(ToString(rep));
    def.orientation = rep;
    frames.Add(def);
    for (int trial = 0; trial < 1000; ++trial) {
      const Eigen::Quaterniond q = RandomRotation(rng);
      const std::vector<double> wire = frames.FromRotation(id, q);
      ASSERT_EQ(static_cast<int>(wire.size()), ValueCount(rep));
      EXPECT_LT(AngleBetween(frames.ToRotation(id, wire), q), 1e-12) << ToString(rep);
    }
    ++id;
  }
}

TEST(FrameRegistry, EulerZyxMatchesTheElementaryRotationProduct) {
  const Eigen::Vector3d ypr(0.3, -0.7, 1.9);
  Eigen::Matrix3d Rz, Ry, Rx;
  const double cy = std::cos(ypr[0]), sy = std::sin(ypr[0]);
  const double cp = std::cos(ypr[1]), sp = std::sin(ypr[1]);
  const double cr = std::cos(ypr[2]), sr = std::sin(ypr[2]);
  Rz << cy, -sy, 0, sy, cy, 0, 0, 0, 1;
  Ry << cp, 0, sp, 0, 1, 0, -sp, 0, cp;
  Rx << 1, 0, 0, 0, cr, -sr, 0, sr, cr;
  EXPECT_TRUE(RotationFromEulerZyx(ypr).isApprox(Rz * Ry * Rx, kTol));
  EXPECT_TRUE(EulerZyxFromRotation(Rz * Ry * Rx).isApprox(ypr, 1e-12));
}

TEST(FrameRegistry, EulerAtGimbalLockStillReproducesTheRotation) {
  for (double pitch : {M_PI / 2, -M_PI / 2}) {
    const Eigen::Matrix3d R = RotationFromEulerZyx({0.4, pitch, -0.2});
    const Eigen::Vector3d e = EulerZyxFromRotation(R);
    EXPECT_DOUBLE_EQ(e[2], 0.0);
    EXPECT_TRUE(RotationFromEulerZyx(e).isApprox(R, 1e-12));
  }
}

TEST(FrameRegistry, SensorToWorldChainsParents) {
  FrameRegistry frames = FrameRegistry::Default();
  FrameDefinition stand{5, "stand", FrameKind::kWorld, 0, Eigen::Isometry3d(Eigen::Translation3d(1, 0, 0))};
  frames.Add(stand);
  Eigen::Isometry3d X_stand_cam(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  X_stand_cam.translation() = Eigen::Vector3d(0, 0, 2);
  FrameDefinition cam{6, "cam", FrameKind::kSensor, 5, X_stand_cam};
  frames.Add(cam);
  const Eigen::Vector3d p_W = frames.WorldFromFrame(6) * Eigen::Vector3d(1, 0, 0);
  EXPECT_TRUE(p_W.isApprox(Eigen::Vector3d(1, 1, 2)));
}

TEST(FrameRegistry, ErrorsNameTheProblem) {
  FrameRegistry frames = CellFrames();
  try {
    frames.Get(42);
    FAIL();
  } catch (const FrameError& e) {
    EXPECT_STREQ(e.what(), "unknown FrameId 42; registered: 0, 1, 10, 11, 100");
  }
  try {
    frames.ToVector(0, {1.0, 2.0});
    FAIL();
  } catch (const FrameError& e) {
    EXPECT_STREQ(e.what(), "FrameId 0 (cartesian_m) expects 3 position values, got 2");
  }
  try {
    frames.WorldFromFrame(100);
    FAIL();
  } catch (const FrameError& e) {
    EXPECT_STREQ(e.what(), "frame 100 ('workpiece') is a workpiece frame and has no fixed pose in the world");
  }
  FrameDefinition orphan{7, "orphan", FrameKind::kSensor, 99, Eigen::Isometry3d::Identity()};
  EXPECT_THROW(
      {
        try {
          frames.Add(orphan);
        } catch (const FrameError& e) {
          EXPECT_STREQ(e.what(), "frame 7 ('orphan') has unknown parent 99");
          throw;
        }
      },
      FrameError);
}

TEST(FrameRegistry, RejectsAParentCycle) {
  FrameRegistry frames = FrameRegistry::Default();
  frames.Add({1, "a", FrameKind::kWorld, 0, Eigen::Isometry3d::Identity()});
  frames.Add({2, "b", FrameKind::kWorld, 1, Eigen::Isometry3d::Identity()});
  try {
    frames.Add({1, "a", FrameKind::kWorld, 2, Eigen::Isometry3d::Identity()});
    FAIL();
  } catch (const FrameError& e) {
    EXPECT_STREQ(e.what(), "frame 1 ('a') would close a parent cycle");
  }
}

struct BadYaml {
  const char* yaml;
  const char* message;
};

TEST(FrameRegistry, MalformedYamlIsRejectedNamingTheKey) {
  const BadYaml cases[] = {
      {"frames: []", "<frames yaml>: frames: expected a non-empty list of frames"},
      {"frames: [{id: 0}]\nextra: 1", "<frames yaml>: extra: unknown key (expected 'frames' or 'defaults')"},
      {"frames: [{id: 0}, {id: 0}]", "<frames yaml>: frames[1].id: duplicate FrameId 0"},
      {"frames: [{id: 0, kind: camera}]",
       "<frames yaml>: frames[0].kind: unknown kind 'camera' (world, sensor or workpiece)"},
      {"frames: [{id: 0, position: inches}]",
       "<frames yaml>: frames[0].position: unknown representation (cartesian_m or cartesian_mm)"},
      {"frames: [{id: 0}, {id: 1, parent: 5}]",
       "<frames yaml>: frames (id 1): unknown parent 5 or a parent cycle"},
      {"frames: [{id: 0}, {id: 1, parent: 0, pose: {position: [0, 0], orientation: [0, 0, 0, 1]}}]",
       "<frames yaml>: frames[1].pose.position: expected 3 values [x, y, z] in m"},
      {"frames: [{id: 0}]\ndefaults: {world: 3}",
       "<frames yaml>: defaults.world: unknown FrameId 3; registered: 0"},
      {"frames: [{id: -1}]", "<frames yaml>: frames[0].id: must be a non-negative integer"},
  };
  for (const auto& c : cases) {
    try {
      FrameRegistry::FromYamlString(c.yaml);
      ADD_FAILURE() << "accepted: " << c.yaml;
    } catch (const FrameError& e) {
      EXPECT_EQ(std::string(e.what()), c.message) << c.yaml;
    }
  }
}

TEST(FrameRegistry, MissingFileIsReported) {
  try {
    FrameRegistry::FromYamlFile("/nonexistent/frames.yaml");
    FAIL();
  } catch (const FrameError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/frames.yaml: cannot open the frame registry file");
  }
}

}  // namespace
}  // namespace hcm::interface

namespace hcm::interface {
namespace {

// An area given end → start in a millimetre frame is the same world box as start → end in metres.
TEST(AreaWorldBox, EitherCornerOrderAndAnyWorldFrame) {
  const FrameRegistry frames = FrameRegistry::FromYamlFile(HCM_SOURCE_DIR "/datasets/interface/frames.yaml");
  const Eigen::Isometry3d X_W_1 = frames.WorldFromFrame(1);
  const Eigen::Vector3d a_W(0.3, -0.1, 0.0), b_W(0.7, 0.2, 0.15);
  auto in_frame_1_mm = [&](const Eigen::Vector3d& p_W) {
    const Eigen::Vector3d p = X_W_1.inverse() * p_W;
    return WorldPosition{FrameId{1}, {1e3 * p.x(), 1e3 * p.y(), 1e3 * p.z()}};
  };
  const Area3D metres{WorldPosition{std::nullopt, {a_W.x(), a_W.y(), a_W.z()}},
                      WorldPosition{std::nullopt, {b_W.x(), b_W.y(), b_W.z()}}};
  const Area3D reversed_mm{in_frame_1_mm(b_W), in_frame_1_mm(a_W)};
  const Eigen::AlignedBox3d box = AreaWorldBox(frames, metres);
  EXPECT_TRUE(box.min().isApprox(a_W, 1e-12));
  EXPECT_TRUE(box.max().isApprox(b_W, 1e-12));
  if (X_W_1.linear().isIdentity(1e-12)) {
    const Eigen::AlignedBox3d other = AreaWorldBox(frames, reversed_mm);
    EXPECT_TRUE(other.min().isApprox(a_W, 1e-9));
    EXPECT_TRUE(other.max().isApprox(b_W, 1e-9));
  }
  const Area3D unknown{WorldPosition{FrameId{77}, {0, 0, 0}}, WorldPosition{std::nullopt, {1, 1, 1}}};
  EXPECT_THROW(AreaWorldBox(frames, unknown), FrameError);
}

// Spec §2.4.1 Area3D: with Cartesian points an axis-aligned box, axis-aligned in the frame of its points. In
// a world frame rotated 45 deg about z, the world box that holds it is the hull of its eight corners (the two
// given corners alone would span a thinner box).
TEST(AreaWorldBox, Area3D_InARotatedFrameIsHeldByTheHullOfItsCorners) {
  FrameRegistry frames = FrameRegistry::Default();
  const Eigen::Isometry3d X_W_R(Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()));
  frames.Add(FrameDefinition{3, "rotated", FrameKind::kWorld, 0, X_W_R});
  const Area3D area{WorldPosition{FrameId{3}, {0.0, 0.0, 0.0}}, WorldPosition{FrameId{3}, {1.0, 1.0, 0.5}}};
  const Eigen::AlignedBox3d box = AreaWorldBox(frames, area);
  const double h = std::sqrt(0.5);
  EXPECT_TRUE(box.min().isApprox(Eigen::Vector3d(-h, 0.0, 0.0), 1e-12)) << box.min().transpose();
  EXPECT_TRUE(box.max().isApprox(Eigen::Vector3d(h, 2 * h, 0.5), 1e-12)) << box.max().transpose();
  // Every point of the area, brought into the world, is inside.
  for (double u : {0.0, 0.3, 1.0})
    for (double v : {0.0, 0.7, 1.0}) EXPECT_TRUE(box.contains(X_W_R * Eigen::Vector3d(u, v, 0.25)));
}

}  // namespace
}  // namespace hcm::interface
