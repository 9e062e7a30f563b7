#pragma once
// Shared helpers of the eval tests: a small generated BOP dataset and GT estimates.
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "eval/results_io.h"
#include "models/model_library.h"
#include "core/random.h"
#include "scenes/generators.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "tests/test_util.h"

namespace testbed {
namespace eval_test {

inline std::filesystem::path TempDir(const std::string& name) {
  return testbed::test::TempDir(name, /*create=*/false);
}

// Writes `num_scenes` tabletop_basic scenes (3 frames each, 8 objects) into `root`.
inline void GenerateDataset(const std::filesystem::path& root, int num_scenes, std::uint64_t seed) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const ScenePreset preset = FindPreset("tabletop_basic");
  Renderer renderer(lib);
  BopWriter writer(root);
  std::vector<BopTarget> targets;
  bool camera_written = false;
  std::vector<int> ids;
  for (int s = 0; s < num_scenes; ++s) {
    const Scene scene = GenerateScene(preset, lib, SceneSeed(seed, s));
    if (!camera_written) {
      writer.WriteCamera(scene.cameras[0].intrinsics, 0.1);
      for (int id : lib.Ids()) ids.push_back(id);
      writer.WriteModels(lib, ids);
      camera_written = true;
    }
    renderer.SetScene(scene);
    SceneWriter sw = writer.BeginScene("test", s);
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      sw.AddFrame(static_cast<int>(k), renderer.Render(scene.cameras[k], RenderOptions{}), scene);
    }
    const std::vector<BopTarget> t = sw.Finish();
    targets.insert(targets.end(), t.begin(), t.end());
  }
  writer.WriteTargets(targets);
}

// One estimate per GT of every target object, at the GT pose (score 1, time 0.1 s).
inline std::vector<PoseEstimate> GtEstimates(const BopReader& reader, const std::string& split) {
  std::vector<PoseEstimate> out;
  for (int scene_id : reader.Scenes(split)) {
    const BopScene s = reader.LoadScene(split, scene_id);
    for (const auto& [im_id, img] : s.images) {
      for (const BopGt& g : img.gts) {
        PoseEstimate e;
        e.scene_id = scene_id;
        e.im_id = im_id;
        e.obj_id = g.obj_id;
        e.score = 1.0;
        e.cam_from_obj = g.cam_from_obj;
        e.time_s = 0.1;
        out.push_back(e);
      }
    }
  }
  return out;
}

}  // namespace eval_test
}  // namespace testbed
