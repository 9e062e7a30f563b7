#pragma once
// What `generate`, `merge` and the closed loop of bench / sweep write the same way into a
// BOP dataset's root: the targets file of a split, ROOT/stats.json over every complete
// scene on disk, and the generator knobs of a preset it records.
//
//   for (const std::string& split : splits) WriteAllTargets(writer, split);
//   WriteDatasetStats(writer.Root(), splits, PresetKnobsJson(preset));
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "scenes/generators.h"

namespace testbed {

class BopWriter;

// test_targets_bop19.json over every complete scene on disk (target instances with
// visib_fract >= 0.1, per image and object); a scene folder without scene.json counts
// every instance. Distractors are in scene_gt.json too (gt_id = scene instance index), so
// the scene's own scene.json says which instances are targets.
void WriteAllTargets(const BopWriter& writer, const std::string& split);

// test_targets_bop19.json for split "test" (and any split not named test_*); for a
// sensor's split test_{type}: test_targets_bop19_{type}.json.
std::string TargetsFileName(const std::string& split);

// ROOT/stats.json over every complete scene on disk (so a resumed, sharded or merged run
// writes the same file). One split: its statistics and the knobs at the top level;
// several (a multi-sensor rig): {"knobs": ..., "splits": {split: statistics}}.
void WriteDatasetStats(const std::filesystem::path& root, const std::vector<std::string>& splits,
                       const nlohmann::json& knobs);

// The generator knobs of a preset, for stats.json "knobs".
nlohmann::json PresetKnobsJson(const ScenePreset& preset);

// Bytes of every regular file under `dir`.
std::uintmax_t FolderBytes(const std::filesystem::path& dir);

}  // namespace testbed
