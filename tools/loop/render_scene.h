#pragma once
// One scene file rendered from every camera of its rig, the library behind `testbed
// render`: a one-scene BOP dataset (split test, or test_CAMERA for rigs of several
// cameras), preview PNGs (preview/) and render.json with ground-truth counts and timing.
//
//   RenderSceneOptions o;
//   o.scene = "scene.json"; o.out = "out";
//   nlohmann::json summary = RenderSceneFile(o);   // render.json
//
// Each camera is captured `repeat` times (timing: median, min, max) with its sensor model
// (or `sensor` for all), seed 0, frame index 0; a moving scene is rendered at each
// camera's time step.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace testbed {

struct RenderSceneOptions {
  std::filesystem::path scene;  // scene JSON file
  std::filesystem::path out;
  std::string sensor;           // for every camera (name or file); "" = each camera's own
  std::string preset;           // the preset that generated the scene: adds its prop models
  int repeat = 1;
  bool normals = false;         // also render normals and object coordinates (timing)
  int threads = 0;
};

// Returns render.json as written. Throws std::invalid_argument naming the scene file or
// the flag (no camera, a prop model without `preset`, a bad sensor).
nlohmann::json RenderSceneFile(const RenderSceneOptions& options);

}  // namespace testbed
