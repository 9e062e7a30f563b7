#pragma once
// The scene a command works on: a scene file (with the preset that made it, for its prop
// models), or scene `index` of `testbed generate --preset P --seed K` (testbed
// export-scene, testbed realism).
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/renderer.h"
#include "tools/loop/scene_capture.h"

namespace testbed {

// scene_path empty: generate from the preset (required then). Adds the preset's props to *lib.
inline Scene ChosenScene(const std::string& scene_path, const std::string& preset_name,
                         std::uint64_t seed, int index, int threads, ModelLibrary* lib) {
  ScenePreset preset;
  if (!preset_name.empty()) {
    preset = FindPreset(preset_name);
    AddPropModels(preset, lib);
  }
  if (!scene_path.empty()) return LoadScene(scene_path, *lib);
  Renderer renderer(*lib);  // occlusion-targeted presets place objects by rendering
  SceneCaptureOptions copt;
  copt.threads = threads;
  std::vector<std::string> warnings;
  return GenerateSceneLayout(preset, *lib, renderer, SceneSeed(seed, static_cast<std::uint64_t>(index)), copt,
                             nullptr, &warnings)
      .scene;
}

// Every camera's image scaled by `s` (width, height, focal lengths; the principal point
// kept on the same ray: (c + 0.5) s - 0.5): the same view at another resolution.
inline void ScaleCameras(Scene* scene, double s) {
  if (!(s > 0) || s > 16) throw std::invalid_argument("--resolution-scale must be in (0, 16]");
  for (CameraSpec& c : scene->cameras) {
    CameraIntrinsics& k = c.intrinsics;
    k.width = static_cast<int>(std::lround(k.width * s));
    k.height = static_cast<int>(std::lround(k.height * s));
    k.fx *= s;
    k.fy *= s;
    k.cx = (k.cx + 0.5) * s - 0.5;
    k.cy = (k.cy + 0.5) * s - 0.5;
  }
}

}  // namespace testbed
