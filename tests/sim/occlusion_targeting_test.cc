// Occlusion targeting: layouts are retried until every target's visib_fract is in range.
#include <gtest/gtest.h>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/occlusion_targeting.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

ScenePreset DensePreset() {
  return ParsePreset(R"({"name": "occl", "generator": "tabletop",
    "objects": [1, 2, 3, 4, 5, 6, 7, 11, 12], "num_objects": 4,
    "distractors": [13, 15, 16], "num_distractors": 3,
    "placement_area": {"size_x": 0.35, "size_y": 0.3}, "min_gap": 0.002,
    "camera": {"intrinsics": {"width": 160, "height": 120, "fx": 130, "fy": 130, "cx": 79.5, "cy": 59.5},
               "distance": 0.8, "elevation_deg": {"min": 20, "max": 40}},
    "frames_per_scene": 2})", "occl.json");
}

TEST(OcclusionTargeting, KeepsLayoutsInRangeDeterministically) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const ScenePreset p = DensePreset();
  Renderer r1(lib), r2(lib);
  OcclusionTargetingOptions o;
  o.visib_fract = {0.95, 1.0};  // unoccluded targets only
  o.attempts = 60;
  int found = 0;
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    o.threads = 1;
    const OcclusionTargetingResult a = GenerateWithOcclusion(p, lib, r1, seed, o);
    o.threads = 2;
    const OcclusionTargetingResult b = GenerateWithOcclusion(p, lib, r2, seed, o);
    EXPECT_TRUE(a.scene == b.scene) << seed;  // any thread count
    EXPECT_EQ(a.chosen, b.chosen);
    if (a.in_range) {
      ++found;
      for (double v : a.visib_fracts) EXPECT_GE(v, 0.95);
    }
    // Never worse than the plain layout (candidate 0 is GenerateScene(seed)).
    OcclusionTargetingOptions one = o;
    one.attempts = 1;
    const OcclusionTargetingResult plain = GenerateWithOcclusion(p, lib, r1, seed, one);
    EXPECT_TRUE(plain.scene.instances == GenerateScene(p, lib, seed).instances);
    EXPECT_GE(a.fraction_in_range, plain.fraction_in_range);
  }
  EXPECT_GE(found, 3);
}

TEST(OcclusionTargeting, ReachesAnOccludedRange) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const ScenePreset p = DensePreset();
  Renderer renderer(lib);
  OcclusionTargetingOptions o;
  o.visib_fract = {0.2, 0.9};  // every target partly occluded
  o.attempts = 40;
  double plain_sum = 0, targeted_sum = 0;
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    const OcclusionTargetingResult t = GenerateWithOcclusion(p, lib, renderer, seed, o);
    OcclusionTargetingOptions one = o;
    one.attempts = 1;
    const OcclusionTargetingResult plain = GenerateWithOcclusion(p, lib, renderer, seed, one);
    targeted_sum += t.fraction_in_range;
    plain_sum += plain.fraction_in_range;
  }
  EXPECT_GT(targeted_sum, plain_sum);
  EXPECT_GT(targeted_sum / 4, 0.6);
  OcclusionTargetingOptions bad;
  bad.attempts = 0;
  EXPECT_THROW(GenerateWithOcclusion(p, lib, renderer, 0, bad), std::invalid_argument);
}

}  // namespace
}  // namespace testbed
