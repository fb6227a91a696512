// Between hcm's workpiece registry and a BOP dataset's models: models_info.json entries from registry models,
// hcm's grasp/end-effector extension file (models/models_hcm.json), and a registry rebuilt from any BOP
// dataset (mesh + symmetries from the BOP files; grasps and tool geometry from models_hcm.json when present,
// none otherwise — the detector then finds poses but offers no grasps).
#pragma once

#include <filesystem>
#include <vector>

#include "hcm/eval/bop.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::eval {

BopModelInfo ModelInfoFor(const perception::WorkpieceModel& model);

// Writes models/models_hcm.json: {"<obj_id>": {name, vacuum: [{point, normal}], jaw: [{center, closing_axis,
// approach, width}], end_effector: {...}}} (lengths in mm).
void WriteHcmModels(const std::filesystem::path& root,
                    const std::vector<const perception::WorkpieceModel*>& models);

// Throws BopError for a malformed models_hcm.json.
perception::WorkpieceRegistry RegistryFromDataset(const BopDataset& dataset);

}  // namespace hcm::eval
