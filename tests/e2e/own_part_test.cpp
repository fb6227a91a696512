// Bring your own part: a part registered from an STL file alone (no grasps, no symmetries given) in the
// default cell, ten of them in the bin, cleared by the function like the shipped parts.
#include <gtest/gtest.h>

#include <cmath>

#include "e2e_util.hpp"
#include "hcm/apps/sim_cell.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::apps {
namespace {

const char* kRegistry = HCM_SOURCE_DIR "/tests/data/parts/coupling_parts.yaml";

TEST(OwnPart, RegisteredFromAnStlAloneItGetsSymmetriesAndGrasps) {
  const perception::WorkpieceRegistry reg = perception::LoadWorkpieceRegistryFile(kRegistry);
  const perception::WorkpieceModel& m = *reg.Find(1);
  EXPECT_NEAR(m.diameter, 0.06 * std::sqrt(1 + 1 + 0.365 * 0.365) / std::sqrt(2.0), 0.01);  // mm honoured
  EXPECT_TRUE(m.symmetries_found);
  EXPECT_TRUE(m.grasps_generated);
  EXPECT_FALSE(m.vacuum_grasps.empty());
  std::cout << "coupling: " << m.symmetries_discrete.size() << " discrete symmetries, "
            << m.symmetries_continuous.size() << " continuous, " << m.vacuum_grasps.size() << " vacuum and "
            << m.jaw_grasps.size() << " jaw grasps generated\n";
}

TEST(OwnPart, ACellOfTenIsClearedWithoutCollisions) {
  hw_sim::CellConfig config = hw_sim::LoadDefaultCell();
  config.workpiece_registry = kRegistry;
  config.workpiece_types = {{1, "coupling"}};
  config.fills = {{"bin", 1, 10}};
  SimCell cell(config, e2e::Deterministic());
  const ClearBinOutcome out = ClearBin(cell, {});
  std::cout << "placed " << out.parts_placed << " of " << out.parts_total << " in " << out.commands
            << " commands, collisions " << out.collision_samples << "\n";
  EXPECT_FALSE(out.fatal);
  EXPECT_EQ(out.parts_total, 10);
  EXPECT_GE(out.parts_placed, 10);  // >= 95 % of 10
  EXPECT_EQ(out.collision_samples, 0);
  EXPECT_EQ(out.speed_limit_violations(), 0);
}

}  // namespace
}  // namespace hcm::apps
