#pragma once
// Background captures and sequence time: what the simulator hands a detector that learns
// the empty scene before the objects arrive (papers 000 and 004: a depth background, a
// mixture of Gaussians over ~1000 empty frames; Detector::Background / LearnBackground),
// and the timestamps of a video preset's captures (Detector::Sequential).
//
// RenderBackground renders `frames` captures of the scene's rig with the objects taken
// out: targets, distractors and moving props (the walking person) go; static props (bin
// walls, floor and table legs, corridor, posters) and the support plane stay. Every frame
// has its own sensor noise (seed = HashKey({scene_seed, kBackgroundStream, frame})) and,
// when flicker_std > 0, its own lighting gain (lights and ambient times
// max(0, 1 + flicker_std * N(0, 1)), keyed by (scene_seed, kFlickerStream, frame)). A
// frame is a pure function of (library, scene, options without threads, frame index): the
// thread count never changes a pixel. Captures carry no ground truth (capture.h); frame f
// is Capture(scene_id, f) with one image per rig camera, timestamp f * frame_period_s.
//
//   BackgroundOptions bo;
//   bo.frames = detector.Background().frames;
//   bo.scene_seed = scene_seed;
//   if (bo.frames > 0) detector.LearnBackground(scene_id, RenderBackground(lib, scene, scene_id, bo));
//
// Video presets (rig "trajectory": camera k is time step k; rig "shopfloor" with frames >
// 1: camera.frame is the time step) stamp their captures with CaptureTimestamp; captures
// of still presets keep timestamp 0.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "detectors/capture.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/scene.h"
#include "sim/sensor.h"

namespace testbed {

// Kinect v1 and most RGB-D cameras: 30 frames per second.
inline constexpr double kDefaultFramePeriodS = 1.0 / 30.0;
// Random-stream tags of the background frames (sensor noise, lighting flicker).
inline constexpr std::uint64_t kBackgroundStream = 0xBAC6ull;
inline constexpr std::uint64_t kFlickerStream = 0xF11Cull;

struct BackgroundOptions {
  int frames = 0;                  // captures to render (0: none)
  std::uint64_t scene_seed = 0;    // the scene's seed (SceneSeed(run seed, scene index))
  double flicker_std = 0;          // relative std of the lighting per frame (0: steady)
  // Indices into scene.cameras that make up the rig; empty: every camera of time step 0
  // (CameraSpec::frame == 0). A video preset's moving camera: pass {0}.
  std::vector<int> cameras;
  double frame_period_s = kDefaultFramePeriodS;  // timestamps: frame f at f * period
  // Replaces every camera's sensor preset (as `--sensor`); null: each camera's own
  // (LoadSensorPreset(camera.sensor)).
  const SensorPreset* sensor = nullptr;
  int threads = 0;  // 0: all cores; results do not depend on it
  // True (BackgroundRequest::colour_only): the still empty scene is rendered once per rig
  // camera (steady light, sensor model without its colour stage, seed of frame 0) and
  // frame f is derived from that render, as a camera recording a still hall: every
  // surface pixel of the clean colour scaled by frame f's flicker gain (in the render's
  // own units, byte = round(255 min(1, gain v / 255)); the background colour stays), then
  // the sensor's colour model with frame f's seed (the noise a render of frame f gets).
  // Frame 0 carries the render's depth; later frames carry colour only (empty depth:
  // copying a 2K depth map per frame cost more than the rest). Without flicker the
  // colour equals a render's bit for bit; with flicker it differs by the rendering's 8-bit
  // rounding (<= 1 step before the colour model) and where the render saturates. Cost:
  // one capture per camera plus `frames` colour-model passes. A photoreal colour preset
  // (Monte Carlo noise of its own per frame) is rendered per frame instead.
  bool derive_from_one_render = false;
  // Names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

// The scene without its objects: instances that are static props (IsPropId, no track)
// stay, in their order; cameras, support, lights and background are kept.
Scene EmptyScene(const Scene& scene);

// `options.frames` captures of the empty scene (see above); `library` holds the scene's
// props. Throws std::invalid_argument on invalid options or a camera index out of range.
std::vector<Capture> RenderBackground(const ModelLibrary& library, const Scene& scene, int scene_id,
                                      const BackgroundOptions& options);

// Frame f's lighting gain: max(0, 1 + flicker_std N(0, 1)) keyed by (scene_seed,
// kFlickerStream, f); 1 without flicker.
double BackgroundFlickerGain(const BackgroundOptions& options, int frame);

// The same frames handed to `sink` one capture at a time, in frame order, rendered in
// parallel batches of `batch_frames` frames: memory holds one batch, not all frames (paper
// 004's ~1000 empty 2K four-camera frames are ~19 GB at once). Frame f is the same capture
// as RenderBackground's frame f for any batch size and thread count.
void RenderBackgroundStream(const ModelLibrary& library, const Scene& scene, int scene_id,
                            const BackgroundOptions& options, const std::function<void(Capture&&)>& sink,
                            int batch_frames = 4);

// True for presets whose captures are frames of a video (rig "trajectory", or rig
// "shopfloor" with more than one time step).
bool IsVideoPreset(const ScenePreset& preset);
// The time of camera `camera_index` of `scene` (generated from `preset`) in seconds since
// the first frame: trajectory k * period, shop floor camera.frame * period, else 0.
double CaptureTimestamp(const ScenePreset& preset, const Scene& scene, int camera_index,
                        double frame_period_s = kDefaultFramePeriodS);

}  // namespace testbed
