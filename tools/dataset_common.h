#pragma once
// What `generate`, `merge` and the closed loop of bench / sweep write the same way
// (implemented in tools/cmd_generate.cc).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace testbed {

class BopWriter;
struct FrameStats;
struct OcclusionTargetingResult;
struct Scene;

// test_targets_bop19.json over every complete scene on disk (target instances with
// visib_fract >= 0.1, per image and object); a scene folder without scene.json counts
// every instance.
void WriteAllTargets(const BopWriter& writer, const std::string& split);

// scene_stats.json of one scene: counts, knobs (support texture, background, ambient,
// lights), occlusion targeting (when given) and per-frame statistics.
nlohmann::json SceneStatsJson(int scene_id, std::uint64_t scene_seed, const Scene& scene,
                              const std::vector<FrameStats>& frames,
                              const OcclusionTargetingResult* targeting);

}  // namespace testbed
