#pragma once
// Scene generators: presets (preset.h; file format in assets/scenes/README.md) -> random
// Scenes, and view samplers.
//
//   ScenePreset p = FindPreset("tabletop_basic");        // assets/scenes/NAME.json or a path
//   ModelLibrary lib = ModelLibrary::Builtin();
//   Scene s = GenerateScene(p, lib, SceneSeed(run_seed, scene_index));
//   // s.cameras[k] ("view0".."view{K-1}") is image k of this BOP scene.
//
// A generated Scene is a pure function of (preset, library, scene_seed): every draw comes
// from testbed::RandomStreams derived from scene_seed (one for the layout, one for
// lights / background / ambient, one for the cameras, so e.g. the cameras do not move
// when a model's size changes how many placement tries the layout takes). No std
// distributions.
//
// Frames of one layout: a BOP scene holds several images of the same layout. The
// generator returns ONE Scene per layout whose cameras are the frames: `frames_per_scene`
// cameras named view0..view{K-1}, each an independent SampleLookAt draw. Renderers treat
// camera k as image k of the scene. With camera.rig_sensors (a multi-sensor rig) each view
// gives one camera per sensor, view-major ("view{k}_{name}"); view k is image k of every
// sensor's BOP split (test_{name}).
//
// Tabletop layout: each object stands upright (model z axis = world z) on the table z = 0
// (its bounding-box bottom touches the table) with a random yaw. Its footprint is the
// model bounding box's xy rectangle, rotated by the yaw and grown by min_gap / 2 on every
// side; footprints must lie inside the placement area (centred on the origin) and must
// not overlap (separating-axis test on the rectangles). Objects are placed largest
// footprint first (so instances come in that order, targets, their duplicates and
// distractors mixed); each gets `max_tries` random positions; an object that does not
// fit is dropped with a warning (fail softly: place as many as fit). With the preset's
// grid_separation, a pose also needs every other item's footprint (ungrown) at least
// empty_cells whole cells of that fixed grid away (scenes/preset.h GridSeparation).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "core/random.h"
#include "scenes/preset.h"
#include "scenes/scene.h"
#include "core/asset_paths.h"

namespace testbed {

// The cameras GenerateScene emits for one view pose (world_from_rig): one "view{k}"
// camera, or one "view{k}_{name}" per rig sensor.
std::vector<CameraSpec> RigCameras(const CameraPreset& camera, int view_index,
                                   const Eigen::Isometry3d& world_from_rig);

// A random scene of the preset's generator. `warnings` (optional) receives one line per
// object that did not fit. Throws SceneError (naming preset.source and the JSON path) if
// an id is not in `library`.
// `timing` (optional) receives the wall-clock seconds spent in physics settling.
struct GenerateTiming {
  double physics_s = 0;
};
Scene GenerateScene(const ScenePreset& preset, const ModelLibrary& library,
                    std::uint64_t scene_seed, std::vector<std::string>* warnings = nullptr,
                    GenerateTiming* timing = nullptr);

// n deterministic, nearly uniform viewpoints on a Fibonacci sphere of `radius` around
// `center` (upper half, z >= center.z, if `hemisphere`); each a world_from_cam LookAt
// towards `center` with up = world z.
std::vector<Eigen::Isometry3d> SampleViewSphere(int n, double radius,
                                                const Eigen::Vector3d& center,
                                                bool hemisphere);

// Eye position for given distance / elevation / azimuth (degrees) around `target`.
Eigen::Vector3d EyeFromSpherical(const Eigen::Vector3d& target, double distance,
                                 double elevation_deg, double azimuth_deg);

// One random world_from_cam looking at `target` from the ranges in `view` (draws, in
// order: distance, elevation, azimuth).
Eigen::Isometry3d SampleLookAt(RandomStream& rng, const ViewRange& view,
                               const Eigen::Vector3d& target = Eigen::Vector3d::Zero());

// Footprint of a model standing upright on the table: the model bounding box's xy
// rectangle under `world_from_obj` (only its yaw and xy translation matter). Corners in
// counter-clockwise order, world xy, metres. Exposed for tests and other generators.
struct Footprint {
  Eigen::Vector2d corners[4];
};
Footprint FootprintOf(const ModelInfo& info, const Eigen::Isometry3d& world_from_obj,
                      double grow = 0);
// True if the two convex quadrilaterals overlap (touching counts as not overlapping).
bool FootprintsOverlap(const Footprint& a, const Footprint& b);

}  // namespace testbed
