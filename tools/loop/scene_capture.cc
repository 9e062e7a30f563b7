// Generate a scene, render and sense it, write its folders (see scene_capture.h).
#include "tools/loop/scene_capture.h"

#include <algorithm>
#include <stdexcept>

#include "core/random.h"
#include "scenes/scene_io.h"
#include "tools/loop/timing.h"

namespace testbed {

std::uint64_t SensorNoiseSeed(std::uint64_t scene_seed) { return HashKey({scene_seed, 0x5E45ull}); }

// Pass 1: the layout, the renderer left on it.
CapturedScene GenerateSceneLayout(const ScenePreset& preset, const ModelLibrary& library, Renderer& renderer,
                                  std::uint64_t scene_seed, const SceneCaptureOptions& options,
                                  SceneCaptureTiming* timing_or_null, std::vector<std::string>* warnings) {
  SceneCaptureTiming own_timing;
  SceneCaptureTiming& timing = timing_or_null ? *timing_or_null : own_timing;
  const double t0 = NowMs();
  CapturedScene out;
  GenerateTiming gtiming;
  out.targeted = preset.target_visib;
  if (out.targeted) {
    OcclusionTargetingOptions topt;
    topt.visib_fract = preset.visib_fract;
    topt.attempts = preset.visib_attempts;
    topt.threads = options.threads;
    out.targeting = GenerateWithOcclusion(preset, library, renderer, scene_seed, topt, warnings);
    out.scene = out.targeting.scene;
  } else {
    out.scene = GenerateScene(preset, library, scene_seed, warnings, &gtiming);
  }
  if (!options.camera_sensor.empty()) {
    for (CameraSpec& c : out.scene.cameras) c.sensor = options.camera_sensor;
  }
  renderer.SetScene(HasMotion(out.scene) ? SceneAtFrame(out.scene, 0) : out.scene);
  timing.layout_ms += NowMs() - t0 - gtiming.physics_s * 1000;
  timing.physics_ms += gtiming.physics_s * 1000;
  return out;
}

namespace {

// Pass 2: every camera rendered, sensed, measured and written to its slot.
void CaptureFrames(const CapturedScene& captured, Renderer& renderer, std::uint64_t scene_seed,
                   const SceneCaptureOptions& options, std::vector<SceneWriter>& writers,
                   std::vector<std::vector<FrameStats>>& frame_stats, SceneCaptureTiming& timing) {
  const Scene& scene = captured.scene;
  const std::size_t slots = writers.size();
  RenderOptions ropt;
  ropt.threads = options.threads;
  // A moving scene (a walking person) is rendered per time step.
  const bool moving = HasMotion(scene);
  int current_frame = 0;
  Scene frame_scene = moving ? SceneAtFrame(scene, 0) : Scene{};
  double render_fraction = 1;  // of the capture time, from this scene's probe
  for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
    const std::size_t slot = k % slots;
    const int im_id = static_cast<int>(k / slots);
    if (moving && scene.cameras[k].frame != current_frame) {
      const double t0 = NowMs();
      current_frame = scene.cameras[k].frame;
      frame_scene = SceneAtFrame(scene, current_frame);
      renderer.SetScene(frame_scene);
      timing.layout_ms += NowMs() - t0;
    }
    const Scene& seen = moving ? frame_scene : scene;
    const double t0 = NowMs();
    const SensorSimulator simulator(renderer, options.sensor_model(scene.cameras[k].sensor));
    const SensorFrame sframe = simulator.Capture(scene.cameras[k], ropt, SensorNoiseSeed(scene_seed), im_id);
    double t1 = NowMs();
    const double capture_ms = t1 - t0;
    if (k == 0 && options.timing_probe) {
      const double p0 = NowMs();
      renderer.Render(simulator.EffectiveCamera(scene.cameras[k]), ropt);
      const double probe = NowMs() - p0;
      timing.probe_ms += probe;
      render_fraction = capture_ms > 0 ? std::min(1.0, probe / capture_ms) : 1.0;
      t1 = NowMs();
    }
    timing.capture_ms += capture_ms;
    timing.render_est_ms += capture_ms * render_fraction;
    frame_stats[slot].push_back(ComputeFrameStats(sframe.frame, seen, ClutterOptions{}));
    const double t2 = NowMs();
    timing.stats_ms += t2 - t1;
    writers[slot].AddSensorFrame(im_id, sframe, seen);
    timing.write_ms += NowMs() - t2;
    ++timing.frames;
    if (options.on_frame) options.on_frame(static_cast<int>(k), sframe, seen);
  }
}

// Pass 3: scene.json and scene_stats.json in every slot's folder, then the folders finished.
void WriteSceneFiles(CapturedScene& captured, int scene_id, std::uint64_t scene_seed,
                     const SceneCaptureOptions& options, std::vector<SceneWriter>& writers,
                     const std::vector<std::vector<FrameStats>>& frame_stats, SceneCaptureTiming& timing) {
  const double t0 = NowMs();
  for (std::size_t slot = 0; slot < writers.size(); ++slot) {
    SceneWriter& sw = writers[slot];
    SaveScene(captured.scene, sw.PartialDir() / "scene.json");
    SceneStatsInput stats;
    stats.scene_id = scene_id;
    stats.scene_seed = scene_seed;
    stats.scene = &captured.scene;
    stats.frames = &frame_stats[slot];
    stats.targeting = captured.targeted ? &captured.targeting : nullptr;
    stats.scene_knob = options.scene_knob;
    WriteSceneStats(sw.PartialDir() / "scene_stats.json", stats);
    sw.Finish();
    captured.final_dirs.push_back(sw.FinalDir());
  }
  timing.write_ms += NowMs() - t0;
}

}  // namespace

CapturedScene GenerateAndCaptureScene(const ScenePreset& preset, const ModelLibrary& library,
                                      Renderer& renderer, BopWriter& writer, int scene_id,
                                      std::uint64_t scene_seed, const SceneCaptureOptions& options,
                                      SceneCaptureTiming* timing, std::vector<std::string>* warnings) {
  if (options.splits.empty()) throw std::invalid_argument("SceneCaptureOptions.splits: must not be empty");
  if (!options.sensor_model) throw std::invalid_argument("SceneCaptureOptions.sensor_model: required");
  SceneCaptureTiming own_timing;
  SceneCaptureTiming& t = timing ? *timing : own_timing;
  CapturedScene captured = GenerateSceneLayout(preset, library, renderer, scene_seed, options, &t, warnings);
  std::vector<SceneWriter> writers;
  for (const std::string& split : options.splits) writers.push_back(writer.BeginScene(split, scene_id));
  std::vector<std::vector<FrameStats>> frame_stats(writers.size());
  CaptureFrames(captured, renderer, scene_seed, options, writers, frame_stats, t);
  WriteSceneFiles(captured, scene_id, scene_seed, options, writers, frame_stats, t);
  return captured;
}

}  // namespace testbed
