// Pick planning (manipulation/src/pick_planning.hpp): the detections as candidates (the detection's grasps,
// else the function's own within the tilt limit), the failure text when none is usable, the destination
// (discharge detection, else the command's pose, else the upper application's error) and the release pose.
#include "../../manipulation/src/pick_planning.hpp"

#include <gtest/gtest.h>

#include "hcm/interface/subsystem_ids.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {
namespace {

hi::SensorPose PoseAt(double x, double y, double z) { return hi::SensorPose{{}, {x, y, z}, {0, 0, 0, 1}}; }
// A TCP pose in the workpiece frame turned by `tilt_deg` about x from straight down (z into the part).
hi::WorkpiecePose GraspTilted(double tilt_deg) {
  const Eigen::Quaterniond r(Eigen::AngleAxisd(M_PI - tilt_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()));
  return hi::WorkpiecePose{{}, {0, 0, 0.02}, {r.x(), r.y(), r.z(), r.w()}};
}

hi::WorkpieceRecognitionResult Detection(hi::WorkpieceTypeId type, double graspability,
                                         std::optional<hi::WorkpiecePose> grasp = {}) {
  hi::WorkpieceRecognitionResult r;
  r.workpiece_type_id = type;
  r.pose = PoseAt(0.5, 0.0, 0.1);
  r.grasp_pose = grasp;
  r.graspability = graspability;
  return r;
}

FunctionCell::Grasp OwnGrasp(double tilt_deg, hi::GripperKind kind = hi::GripperKind::kVacuum) {
  FunctionCell::Grasp g;
  g.X_MG.linear() =
      Eigen::AngleAxisd(M_PI - tilt_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  g.kind = kind;
  return g;
}

TEST(CandidatesFrom, DetectionGraspsBestFirstOtherTypesAndGraspLessResultsRejected) {
  FunctionCell cell;
  hi::WorkpieceRecognitionResultList found;
  found.workpieces = {Detection(3, 0.2, GraspTilted(0)), Detection(4, 0.9, GraspTilted(0)),
                      Detection(3, 0.7, GraspTilted(10)), Detection(3, 0.8)};
  const CandidateList list = CandidatesFrom(found, 3, cell, hi::GripperKind::kVacuum, PickPlaceConfig{});
  ASSERT_EQ(list.candidates.size(), 2u);
  EXPECT_EQ(list.candidates[0].index, 2);  // graspability 0.7 before 0.2
  EXPECT_EQ(list.candidates[1].index, 0);
  EXPECT_FALSE(list.candidates[0].synthesised);
  EXPECT_NEAR(TiltDeg(list.candidates[0].X_W_M * list.candidates[0].X_MG), 10.0, 1e-9);
  ASSERT_EQ(list.rejected.size(), 2u);
  EXPECT_EQ(list.rejected[0], "result 1 is of type 4");
  // The list has grasp poses: the detection judged result 3 ungraspable.
  EXPECT_EQ(list.rejected[1], "result 3 has no grasp pose");
}

TEST(CandidatesFrom, OwnGraspsForTheCellsToolWithinTheTiltLimitLeastTiltedFirst) {
  FunctionCell cell;
  cell.workpiece_grasps[3] = {OwnGrasp(40), OwnGrasp(5), OwnGrasp(80),
                              OwnGrasp(0, hi::GripperKind::kParallelJaw), OwnGrasp(20)};
  PickPlaceConfig config;
  config.grasps_per_detection = 2;
  hi::WorkpieceRecognitionResultList found;
  found.workpieces = {Detection(3, 0.5)};
  const CandidateList list = CandidatesFrom(found, 3, cell, hi::GripperKind::kVacuum, config);
  ASSERT_EQ(list.candidates.size(), 2u);
  EXPECT_TRUE(list.candidates[0].synthesised);
  EXPECT_NEAR(TiltDeg(list.candidates[0].X_W_M * list.candidates[0].X_MG), 5.0, 1e-9);
  EXPECT_NEAR(TiltDeg(list.candidates[1].X_W_M * list.candidates[1].X_MG), 20.0, 1e-9);

  config.max_grasp_tilt_deg = 3.0;
  const CandidateList none = CandidatesFrom(found, 3, cell, hi::GripperKind::kVacuum, config);
  EXPECT_TRUE(none.candidates.empty());
  ASSERT_EQ(none.rejected.size(), 1u);
  EXPECT_EQ(
      none.rejected[0],
      "result 0 has no grasp pose and none of the function's 4 grasps for type 3 approaches within 3 deg "
      "of straight down");
  EXPECT_EQ(NoCandidateMessage(found, "", 3, none.rejected),
            "work detection found 1 workpiece(s) of type 3 in the work area, none graspable (" +
                none.rejected[0] + ")");
  EXPECT_EQ(NoCandidateMessage({}, "", 3, {}),
            "work detection found no workpiece of type 3 in the work area");
}

TEST(CandidatesFrom, NonFinitePosesAndUnknownFramesAreRejectedInWords) {
  FunctionCell cell;
  hi::WorkpieceRecognitionResultList found;
  found.workpieces = {Detection(3, 0.5, GraspTilted(0)), Detection(3, 0.5, GraspTilted(0))};
  found.workpieces[0].pose.position[0] = std::nan("");
  found.workpieces[1].pose.frame_id = 42;
  const CandidateList list = CandidatesFrom(found, 3, cell, hi::GripperKind::kVacuum, PickPlaceConfig{});
  EXPECT_TRUE(list.candidates.empty());
  ASSERT_EQ(list.rejected.size(), 2u);
  EXPECT_EQ(list.rejected[0], "result 0 has a non-finite pose");
  EXPECT_NE(list.rejected[1].find("result 1: "), std::string::npos);
  EXPECT_NE(list.rejected[1].find("42"), std::string::npos) << list.rejected[1];
}

TEST(DestinationFrom, DetectionFirstThenTheCommandsPoseThenTheUpperApplication) {
  const hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::WorkCommand cmd;
  cmd.discharge_pose = hi::WorldPose{{}, {0.1, 0.2, 0.3}, {0, 0, 0, 1}};

  const auto detected = hi::CallResult<hi::DischargePositionResult>::Ok({PoseAt(0.4, 0.5, 0.6), 0.9});
  Destination d = DestinationFrom(frames, cmd, detected, true);
  ASSERT_TRUE(d.X_W_place);
  EXPECT_EQ(d.source, "discharge detection");
  EXPECT_LT((d.X_W_place->translation() - Eigen::Vector3d(0.4, 0.5, 0.6)).norm(), 1e-12);
  EXPECT_TRUE(d.notes.empty());

  const auto failed =
      hi::CallResult<hi::DischargePositionResult>::Error(hi::CallStatus::Code::kTimeout, "no answer");
  d = DestinationFrom(frames, cmd, failed, true);
  ASSERT_TRUE(d.X_W_place);
  EXPECT_EQ(d.source, "command discharge pose");
  ASSERT_EQ(d.notes.size(), 1u);
  EXPECT_EQ(d.notes[0].subsystem_id, hi::subsystem::kDischargeDetection);
  EXPECT_NE(d.notes[0].message.find("discharge detection failed ("), std::string::npos) << d.notes[0].message;
  EXPECT_TRUE(d.errors.empty());

  cmd.discharge_pose.reset();
  d = DestinationFrom(frames, cmd, failed, true);
  EXPECT_FALSE(d.X_W_place);
  ASSERT_EQ(d.errors.size(), 2u);
  EXPECT_EQ(d.errors[0].subsystem_id, hi::subsystem::kDischargeDetection);
  EXPECT_EQ(d.errors[1].subsystem_id, hi::subsystem::kUpperApplication);
  EXPECT_EQ(d.errors[1].message,
            "no destination: discharge detection gave none and the command has no discharge pose");

  d = DestinationFrom(frames, cmd, std::nullopt, false);
  ASSERT_EQ(d.errors.size(), 1u);
  EXPECT_EQ(
      d.errors[0].message,
      "no destination: the command has no discharge pose, and this cell has no discharge detection subsystem "
      "for a candidate area");
}

TEST(ReleasePart, TheSymmetricCopyNearestThePickedOrientationRaisedByTheReleaseHeight) {
  PickPlaceConfig config;
  config.release_height = 0.02;
  Candidate picked;
  picked.X_W_M.linear() = Eigen::AngleAxisd(3.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d X_W_place = Eigen::Isometry3d::Identity();
  X_W_place.translation() = Eigen::Vector3d(0.3, 0.0, 0.1);
  const std::vector<Eigen::Isometry3d> symmetries = {
      Eigen::Isometry3d::Identity(), Eigen::Isometry3d(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()))};
  const Eigen::Isometry3d X = ReleasePart(config, &symmetries, X_W_place, picked);
  EXPECT_LT((X.translation() - Eigen::Vector3d(0.3, 0.0, 0.12)).norm(), 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(X.linear()).angle(), M_PI, 1e-9);  // the half turn is nearer to 3 rad

  config.place_orientation = PickPlaceConfig::PlaceOrientation::kKeepPicked;
  EXPECT_TRUE(ReleasePart(config, &symmetries, X_W_place, picked).linear().isApprox(picked.X_W_M.linear()));
}

}  // namespace
}  // namespace hcm::manipulation
