#pragma once
// Layouts whose targets are as occluded as asked: generate a candidate scene, render its
// ground truth only (no colour), and keep it when every target of every view has its
// visib_fract in the requested range; otherwise try the next candidate.
//
//   OcclusionTargetingOptions o;  o.visib_fract = {0.3, 0.7};  o.attempts = 20;
//   Renderer renderer(library);
//   OcclusionTargetingResult r = GenerateWithOcclusion(preset, library, renderer, seed, o);
//   // r.scene: the first candidate whose targets are all in range, or the best one.
//
// Candidate a (0-based) is GenerateScene(preset, library, CandidateSeed(scene_seed, a)),
// with CandidateSeed(s, 0) = s, so a layout that is already in range is the one plain
// generation gives. "Best" is the largest fraction of (target, view) pairs in range,
// ties to the earlier candidate. Deterministic: a pure function of (preset, library,
// scene_seed, options), whatever the thread count. It lives in sim/ because it renders
// (scenes/ may not link sim/).
#include <cstdint>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/renderer.h"

namespace testbed {

struct OcclusionTargetingOptions {
  Range visib_fract{0, 1};  // wanted visib_fract of each target in each view
  int attempts = 20;        // candidates at most (>= 1)
  int threads = 0;          // render threads (0 = all cores); results do not depend on it
  // Targets outside the image (px_count_all == 0) count as out of range.
  bool IsValid(std::string* error) const;
};

struct OcclusionTargetingResult {
  Scene scene;
  int attempts = 0;           // candidates generated and rendered
  int chosen = 0;             // index of the chosen candidate
  bool in_range = false;      // every (target, view) pair of the chosen scene is in range
  double fraction_in_range = 0;  // of the chosen scene's (target, view) pairs
  std::vector<double> visib_fracts;  // chosen scene, view-major, targets in scene order
};

std::uint64_t CandidateSeed(std::uint64_t scene_seed, int attempt);

// `renderer` is left holding the chosen scene. Throws std::invalid_argument on bad
// options, and what GenerateScene / Renderer throw.
OcclusionTargetingResult GenerateWithOcclusion(const ScenePreset& preset, const ModelLibrary& library,
                                               Renderer& renderer, std::uint64_t scene_seed,
                                               const OcclusionTargetingOptions& options,
                                               std::vector<std::string>* warnings = nullptr);

}  // namespace testbed
