#include "sim/occlusion_targeting.h"

#include <stdexcept>

namespace testbed {

bool OcclusionTargetingOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(visib_fract.min >= 0 && visib_fract.min <= visib_fract.max && visib_fract.max <= 1))
    return fail("OcclusionTargetingOptions.visib_fract: need 0 <= min <= max <= 1");
  if (attempts < 1) return fail("OcclusionTargetingOptions.attempts = " + std::to_string(attempts) + ": must be >= 1");
  if (threads < 0) return fail("OcclusionTargetingOptions.threads: must be >= 0");
  return true;
}

std::uint64_t CandidateSeed(std::uint64_t scene_seed, int attempt) {
  return attempt == 0 ? scene_seed : HashKey({scene_seed, 0x0CC1u, static_cast<std::uint64_t>(attempt)});
}

OcclusionTargetingResult GenerateWithOcclusion(const ScenePreset& preset, const ModelLibrary& library,
                                               Renderer& renderer, std::uint64_t scene_seed,
                                               const OcclusionTargetingOptions& options,
                                               std::vector<std::string>* warnings) {
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  RenderOptions ropt;
  ropt.color = false;
  ropt.depth = false;
  ropt.ground_truth = true;
  ropt.threads = options.threads;

  OcclusionTargetingResult best;
  best.fraction_in_range = -1;
  std::vector<std::string> best_warnings;
  for (int a = 0; a < options.attempts; ++a) {
    std::vector<std::string> w;
    Scene scene = GenerateScene(preset, library, CandidateSeed(scene_seed, a), &w);
    scene.name = preset.name + "_" + std::to_string(scene_seed);  // the scene's name, not the candidate's
    renderer.SetScene(scene);
    std::vector<double> visib;
    int pairs = 0, in = 0;
    // A candidate that can no longer beat the best one (every remaining pair in range would
    // not be enough: "best" needs a strictly larger fraction) is dropped without rendering
    // its remaining views; the choice is the same as with every view rendered.
    int targets = 0;
    for (const ObjectInstance& inst : scene.instances) targets += inst.is_target ? 1 : 0;
    const int total_pairs = targets * static_cast<int>(scene.cameras.size());
    bool dropped = false;
    for (const CameraSpec& cam : scene.cameras) {
      if (best.fraction_in_range >= 0 && total_pairs > 0 &&
          static_cast<double>(in + total_pairs - pairs) / total_pairs <= best.fraction_in_range) {
        dropped = true;
        break;
      }
      const Frame f = renderer.Render(cam, ropt);
      for (const InstanceGt& g : f.gt.instances) {
        if (!g.is_target) continue;
        visib.push_back(g.visib_fract);
        ++pairs;
        if (g.px_count_all > 0 && g.visib_fract >= options.visib_fract.min &&
            g.visib_fract <= options.visib_fract.max) {
          ++in;
        }
      }
    }
    const double frac = pairs > 0 ? static_cast<double>(in) / pairs : 0.0;
    best.attempts = a + 1;
    if (!dropped && frac > best.fraction_in_range) {
      best.scene = std::move(scene);
      best.chosen = a;
      best.fraction_in_range = frac;
      best.in_range = pairs > 0 && in == pairs;
      best.visib_fracts = std::move(visib);
      best_warnings = std::move(w);
    }
    if (best.in_range) break;
  }
  if (best.chosen != best.attempts - 1) renderer.SetScene(best.scene);
  if (warnings) {
    warnings->insert(warnings->end(), best_warnings.begin(), best_warnings.end());
    if (!best.in_range) {
      warnings->push_back(best.scene.name + ": no layout with every target's visib_fract in [" +
                          std::to_string(options.visib_fract.min) + ", " +
                          std::to_string(options.visib_fract.max) + "] in " +
                          std::to_string(best.attempts) + " tries; kept the best (" +
                          std::to_string(static_cast<int>(100 * best.fraction_in_range + 0.5)) +
                          "% of targets in range)");
    }
  }
  return best;
}

}  // namespace testbed
