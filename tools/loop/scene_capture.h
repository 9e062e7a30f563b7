#pragma once
// Generate one scene of a preset, then render and sense every camera and write the scene's
// folders: the one step that `testbed generate` (tools/loop/generate.h) and the closed loop
// (tools/loop/closed_loop.h) both run, so a bench or sweep dataset equals a generate
// dataset of the same preset, seed and sensor.
//
//   SceneCaptureOptions o;
//   o.splits = {"test"};
//   o.sensor_model = [&](const std::string& name) -> const SensorPreset& { ... };
//   SceneCaptureTiming timing;
//   CapturedScene s = GenerateAndCaptureScene(preset, lib, renderer, writer, i,
//                                             SceneSeed(seed, i), o, &timing, &warnings);
//
// The passes, in order:
//   1. layout: GenerateScene (or GenerateWithOcclusion when the preset has "visib_fract");
//      with `camera_sensor` every camera's sensor is renamed to it (recorded in scene.json);
//      the renderer is left on the scene (a moving scene: on its time step 0);
//   2. capture: camera k goes to slot k % slots (split splits[slot], image k / slots); a
//      moving scene is rendered at each camera's time step; the sensor model of the camera's
//      sensor name (`sensor_model`); noise keyed by HashKey({scene_seed, 0x5E45}), the image
//      index and the camera name; per-frame statistics (sim/scene_stats.h); each frame goes
//      to its slot's SceneWriter and to `on_frame`;
//   3. scene files: scene.json and scene_stats.json in every slot's folder, then Finish().
// Output bytes are a function of (preset, library contents used, scene seed, options),
// for any thread count.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/scene.h"
#include "sim/bop_dataset.h"
#include "sim/occlusion_targeting.h"
#include "sim/renderer.h"
#include "sim/scene_stats.h"
#include "sim/sensor.h"

namespace testbed {

struct SceneCaptureOptions {
  int threads = 0;  // renderer and occlusion-targeting threads (0 = all cores)
  // One split per slot (a multi-sensor rig written as one split per sensor: camera k of a
  // scene goes to slot k % splits.size()). Must not be empty.
  std::vector<std::string> splits = {"test"};
  // Non-empty: every camera's sensor name is replaced by it before rendering (generate's
  // --sensor; scene.json then names it).
  std::string camera_sensor;
  // The sensor model of a camera's sensor name. Required.
  std::function<const SensorPreset&(const std::string& sensor_name)> sensor_model;
  // Times one exact re-render of each scene's first camera, to split the capture time
  // into render and sensor model (generate's timing); changes no output byte.
  bool timing_probe = false;
  // Non-empty: scene_stats.json knobs get "scene" = this (a sweep's per-scene breakdowns).
  std::string scene_knob;
  // Called after each camera's frame was written: camera index k, the sensed frame and
  // the scene it was rendered from (the time step of a moving scene).
  std::function<void(int camera_index, const SensorFrame& frame, const Scene& seen)> on_frame;
};

// Milliseconds, summed over the scenes run with the same timing object.
struct SceneCaptureTiming {
  double layout_ms = 0;      // generation without physics (incl. occlusion-targeting retries,
                             // a moving scene's time steps)
  double physics_ms = 0;     // GenerateTiming::physics_s (untargeted scenes)
  double capture_ms = 0;     // render + sensor model
  double render_est_ms = 0;  // of capture_ms, the render's estimated share (timing_probe)
  double probe_ms = 0;       // the probe re-renders themselves (not in capture_ms)
  double stats_ms = 0;       // per-frame statistics
  double write_ms = 0;       // images, scene.json, scene_stats.json, Finish
  long frames = 0;
};

struct CapturedScene {
  Scene scene;                          // as generated (cameras renamed by camera_sensor)
  bool targeted = false;                // the preset's occlusion targeting ran
  OcclusionTargetingResult targeting;   // when targeted
  std::vector<std::filesystem::path> final_dirs;  // one scene folder per slot
};

// Pass 1 alone (the Python module's scenes and frames, python/): the layout of scene
// `scene_seed`, the renderer left on it (a moving scene: on its time step 0). `timing` may
// be null.
CapturedScene GenerateSceneLayout(const ScenePreset& preset, const ModelLibrary& library, Renderer& renderer,
                                  std::uint64_t scene_seed, const SceneCaptureOptions& options,
                                  SceneCaptureTiming* timing, std::vector<std::string>* warnings);
// The seed of a scene's sensor noise (pass 2: camera k is captured with this seed and frame
// index k / slots).
std::uint64_t SensorNoiseSeed(std::uint64_t scene_seed);

// Runs the three passes above for scene `scene_id` of `preset`. `library` holds every model
// the preset's scenes use (targets, distractors, props) and `renderer` was built over it.
// Throws what the generator, renderer, sensor models and writer throw.
CapturedScene GenerateAndCaptureScene(const ScenePreset& preset, const ModelLibrary& library,
                                      Renderer& renderer, BopWriter& writer, int scene_id,
                                      std::uint64_t scene_seed, const SceneCaptureOptions& options,
                                      SceneCaptureTiming* timing, std::vector<std::string>* warnings);

}  // namespace testbed
