#pragma once
// Scene generators: presets (JSON generator configs) -> random Scenes, and view samplers.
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
// distractors mixed);
// each gets `max_tries`
// random positions; an object that does not fit is dropped with a warning (fail softly:
// place as many as fit).
//
// Preset JSON (strict like scene files: unknown keys, wrong types, bad ranges throw
// SceneError "FILE: /json/pointer: constraint"). RANGE is a number (fixed value) or
// {"min": a, "max": b} with a <= b, drawn uniformly; INT_RANGE the same with integers.
// {
//   "name": "tabletop_basic",                       required
//   "description": "...",                           optional, free text
//   "generator": "tabletop",                        required: "tabletop" or "places"
//                                                   (paper 001's corridor, "places" below)
//   "objects": [1, 2, 3],                           required, model ids (targets), distinct
//   "num_objects": INT_RANGE,                       required, 0 <= min <= max <= #objects;
//                                                   drawn without replacement
//   "always_objects": [ids],                        optional, default []: ids of "objects"
//                                                   that are among the targets of every
//                                                   scene (the rest of the num_objects
//                                                   drawn from the others); needs
//                                                   num_objects.min >= #always_objects
//   "absent_objects": [ids],                        optional, default []: ids of "objects"
//                                                   never placed (in the object list, so
//                                                   in a detector's modelbase, but never in
//                                                   a scene); num_objects.max <= #objects -
//                                                   #absent_objects; disjoint from always
//   "duplicates": INT_RANGE,                        optional, default 0: extra target
//                                                   instances, each a copy of a uniformly
//                                                   drawn already-chosen target (none when
//                                                   no target was drawn); own random
//                                                   stream, so the choice of targets and
//                                                   distractors does not depend on it;
//                                                   0 <= min <= max <= 64
//   "distractors": [ids],                           optional, default [] (is_target false)
//   "num_distractors": INT_RANGE,                   optional, default 0, max <= #distractors
//   "support": {... as in a scene file ...},        optional
//   "placement_area": {"size_x": m, "size_y": m},   optional, default the support size;
//                                                   must fit on an enabled support
//   "min_gap": 0.01,                                optional, metres between footprints
//   "yaw_deg": RANGE,                               optional, default 0..360
//   "max_tries": 200,                               optional, tries per object, > 0
//   "background": [r, g, b] or {"min": [3], "max": [3]},   optional
//   "lights": [scene-file lights]                   optional fixed list, or random:
//             {"count": INT_RANGE, "elevation_deg": RANGE, "azimuth_deg": RANGE,
//              "intensity": RANGE}                  directional lights from the sky
//   "ambient": RANGE,                               optional, >= 0
//   "shadows": false,                               optional
//   "camera": {                                     required
//     "sensor": "ideal",                            optional
//     "intrinsics": {width, height, fx, fy, cx, cy},  required
//     "distance": RANGE,                            required, metres eye-to-target, > 0
//     "elevation_deg": RANGE,                       required, above the table, (0, 90]
//     "azimuth_deg": RANGE,                         optional, default 0..360 (from +x to +y)
//     "look_at_jitter": 0.05,                       optional, metres: target = origin +
//                                                   (U(-j, j), U(-j, j), 0)
//     "min_depth": 0.05, "max_depth": 10.0,         optional
//     "rig_sensors": [                              optional multi-sensor rig (Kinect RGB +
//       {"name": "depth",                           depth, stereo pair): the view pose is the
//        "sensor": "kinect_v1",                     rig body; each sensor becomes one camera
//        "intrinsics": {...},                       "view{k}_{name}" with world_from_cam =
//        "cam_from_rig": POSE,                      world_from_rig * cam_from_rig^-1. name:
//        "min_depth": m, "max_depth": m}, ...]},    [a-z0-9_]+, unique (BOP split
//                                                   test_{name}); sensor default "ideal";
//                                                   intrinsics / depth range default the
//                                                   camera's; cam_from_rig a scene-file pose
//                                                   (default identity). Excludes "sensor".
//   "frames_per_scene": 1,                          optional, K >= 1 cameras per layout
//                                                   (look_at_random rig only)
//   "placement": "upright",                         optional, "upright" (footprints, as
//                                                   above) or "drop": random xy in the
//                                                   placement area (or bin), then
//                                                   SettleScene (physics.h) drops every
//                                                   object with a random orientation
//   "bin": {"size_x": m, "size_y": m, "height": m, "wall_thickness": 0.01},
//                                                   optional, "drop" only: static walls;
//                                                   the drop area is the bin's inside;
//   "bin": {..., "visible": true, "color": [3]}     the walls are rendered as prop 900
//                                                   (props.h), a non-target instance
//                                                   appended after the objects
//   "person": {"height": 1.75, "speed": 1.2,        optional: paper 004's walking person,
//              "frame_interval_s": 0.5,             a non-target instance moving along a
//              "stride": 1.4, "clearance": 0.4}     straight line past the table over the
//                                                   shopfloor rig's "frames" (props 910+)
//   "floor": {"z": -0.75, "size_x": 8, "size_y": 5, "color": [3]}
//                                                   optional: floor + table legs (prop 902)
//   "places": {"length": 14, "width": 2.2, "height": 2.6, "places": 6,
//              "views_per_place": 3, "distance": RANGE, "angle_deg": RANGE,
//              "offset": 0.33, "poster_width": 0.6, "poster_height": 0.45,
//              "poster_centre_z": 1.45, "doors": 3, "cabinets": 4, "layout_seed": 1,
//              "wall_color": [3]}                   generator "places" only (PlacesOptions);
//                                                   the support is the corridor floor
//                                                   (its size must be length x width);
//                                                   "objects" stand on cabinet tops; the
//                                                   camera keys and "rig" are ignored
//                                                   there (except intrinsics / sensor /
//                                                   depth range)
//   "physics": {"steps", "time_step", "max_time_s", "friction", "restitution",
//               "drop_gap"},                        optional, "drop" only (SettleOptions)
//   "support_textures": ["wood", "checker", ...],   optional: one drawn per scene
//                                                   (replaces support.texture)
//   "visib_fract": {"min": a, "max": b},            optional, 0 <= a <= b <= 1: every
//   "visib_attempts": 20,                           target of every view should be this
//                                                   visible; sim/occlusion_targeting.h
//                                                   retries layouts (GenerateScene itself
//                                                   ignores it)
//   "rig": {"type": "look_at_random"}               optional camera rig (rigs.h), one of
//     {"type": "quarter_sphere", "distance": 0.8, "views_per_row": [6, 5],
//      "azimuth_deg": {"min": -90, "max": 90}, "elevation_deg": {"min": 0, "max": 45},
//      "front_azimuth_deg": RANGE}                  (front drawn per scene)
//     {"type": "view_sphere", "views": 20, "distance": 0.8, "hemisphere": true}
//     {"type": "turntable", "views": 36, "distance": 1.0, "elevation_deg": 30,
//      "start_azimuth_deg": RANGE}
//     {"type": "trajectory", "frames": 300, "keyframes": 6, "distance": RANGE,
//      "elevation_deg": RANGE, "azimuth_sweep_deg": 180, "target_jitter": 0.05}
//                                                   (keys drawn per scene)
//     {"type": "shopfloor", "cameras": 4, "size_x": 8, "size_y": 5,
//      "mount_height": 1.8, "frames": 1}            frames: time steps; camera k is
//                                                   camera k % cameras at step k / cameras
//                                                   (CameraSpec::frame)
//   With a rig other than look_at_random the camera's "distance" / "elevation_deg" are
//   still required (they document the nominal view) but the rig decides the poses.
// }
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "core/random.h"
#include "scenes/physics.h"
#include "scenes/rigs.h"
#include "scenes/scene.h"
#include "scenes/scene_io.h"
#include "core/asset_paths.h"

namespace testbed {

// Uniform range [min, max]; min == max is a fixed value.
struct Range {
  double min = 0, max = 0;
  double Sample(RandomStream& rng) const { return min == max ? min : rng.Uniform(min, max); }
};
struct IntRange {
  int min = 0, max = 0;
  int Sample(RandomStream& rng) const { return min == max ? min : rng.UniformInt(min, max); }
};

// Camera placement: eye at `distance` from the target, `elevation_deg` above the
// horizontal plane through the target (90 = straight down), `azimuth_deg` around world z
// measured from +x towards +y. Angles are drawn uniformly in degrees.
struct ViewRange {
  Range distance{0.9, 1.1};         // metres
  Range elevation_deg{45, 70};
  Range azimuth_deg{0, 360};
};

// One sensor of a multi-sensor rig (CameraPreset::rig_sensors).
struct RigSensorPreset {
  std::string name;             // camera name suffix and BOP split suffix (test_{name})
  std::string sensor = "ideal";
  CameraIntrinsics intrinsics;  // default: the camera preset's
  Eigen::Isometry3d cam_from_rig = Eigen::Isometry3d::Identity();
  double min_depth = 0.05, max_depth = 10.0;  // default: the camera preset's
};

struct CameraPreset {
  std::string sensor = "ideal";
  CameraIntrinsics intrinsics;
  ViewRange view;
  double look_at_jitter = 0;  // metres
  double min_depth = 0.05, max_depth = 10.0;
  // Empty: one camera per view (named view{k}). Else one camera per view and rig sensor,
  // view-major: view0_{sensors[0].name}, view0_{sensors[1].name}, view1_..., each at
  // world_from_rig * cam_from_rig^-1 (world_from_rig = the view pose).
  std::vector<RigSensorPreset> rig_sensors;
};

// The cameras GenerateScene emits for one view pose (world_from_rig): one "view{k}"
// camera, or one "view{k}_{name}" per rig sensor.
std::vector<CameraSpec> RigCameras(const CameraPreset& camera, int view_index,
                                   const Eigen::Isometry3d& world_from_rig);

struct LightRandomization {
  IntRange count{1, 2};
  Range elevation_deg{35, 85};
  Range azimuth_deg{0, 360};
  Range intensity{0.4, 0.8};
};

struct RigPreset {
  enum class Type { kLookAtRandom, kQuarterSphere, kViewSphere, kTurntable, kTrajectory, kShopFloor };
  Type type = Type::kLookAtRandom;
  std::string name = "look_at_random";  // the JSON "type"
  QuarterSphereOptions quarter_sphere;
  Range front_azimuth_deg{0, 0};        // quarter_sphere, per scene
  int view_sphere_views = 20;
  double view_sphere_distance = 0.8;
  bool view_sphere_hemisphere = true;
  TurntableOptions turntable;
  Range start_azimuth_deg{0, 0};        // turntable, per scene
  TrajectoryOptions trajectory;
  ShopFloorOptions shopfloor;
  int shopfloor_frames = 1;  // shopfloor: time steps (camera k = step * cameras + camera)
};

// Paper 001's indoor places (generator "places"): a corridor with textured posters on its
// walls (one per place), doors and cabinets; every scene is one visit of all places,
// `views_per_place` times over (camera k = pass * places + place, so each place is
// revisited). Each view looks at its place's poster from `distance` at `angle_deg`
// about the vertical to the wall normal, displaced by up to +-offset along the wall and
// in height (the paper: 1 m, -60..60 deg, 33 cm).
struct PlacesOptions {
  double length = 14.0, width = 2.2, height = 2.6;  // corridor, metres
  int places = 6;                                    // posters, alternating walls
  int views_per_place = 3;
  Range distance{0.8, 1.3};     // metres, camera to poster
  Range angle_deg{-60, 60};     // viewing direction vs the wall normal, about z
  double offset = 0.33;         // metres, station displacement along the wall / in height
  double poster_width = 0.6, poster_height = 0.45, poster_centre_z = 1.45;  // metres
  int doors = 3;                // per wall
  int cabinets = 4;             // along the walls; objects stand on them
  std::uint64_t layout_seed = 1;  // corridor layout (shared by every scene of a run)
  Eigen::Vector3f wall_color{0.82f, 0.80f, 0.74f};
};

// Paper 004's walking person (a non-target distractor, props.h): walks a straight line
// past the table, `speed` m/s, one shop-floor time step every `frame_interval_s`.
struct PersonOptions {
  bool enabled = false;
  double height = 1.75;           // metres
  double speed = 1.2;             // m/s
  double frame_interval_s = 0.5;  // seconds between time steps
  double stride = 1.4;            // metres per gait cycle
  double clearance = 0.4;         // metres between the table edge and the path
};

// A floor below the table with four table legs (props.h id 902).
struct FloorOptions {
  bool enabled = false;
  double z = -0.75;                 // metres (the table top is z = 0)
  double size_x = 8.0, size_y = 5.0;
  Eigen::Vector3f color{0.45f, 0.45f, 0.47f};
};

struct ScenePreset {
  std::string name;
  std::string description;
  std::string source;  // file it was read from (names errors found while generating)
  std::string generator = "tabletop";
  std::vector<int> objects;      // target model ids
  IntRange num_objects{1, 1};
  std::vector<int> always_objects;  // of `objects`: a target of every scene
  std::vector<int> absent_objects;  // of `objects`: never placed (modelbase only)
  IntRange duplicates{0, 0};        // extra copies of chosen targets
  std::vector<int> distractors;  // distractor model ids
  IntRange num_distractors{0, 0};
  SupportPlane support;
  double placement_size_x = 1.2, placement_size_y = 0.8;  // metres, centred on origin
  double min_gap = 0.01;                                   // metres
  Range yaw_deg{0, 360};
  int max_tries = 200;
  Eigen::Vector3f background_min{0.35f, 0.37f, 0.40f};
  Eigen::Vector3f background_max{0.35f, 0.37f, 0.40f};
  bool random_lights = false;
  std::vector<Light> lights{Light{}};  // used when !random_lights
  LightRandomization light_randomization;  // used when random_lights
  Range ambient{0.3, 0.3};
  bool shadows = false;
  CameraPreset camera;
  int frames_per_scene = 1;
  // Stress knobs (see the schema above).
  bool drop = false;                     // "placement": "drop"
  SettleOptions physics;                 // drop: bin, friction, steps, ...
  std::vector<std::string> support_textures;  // empty: support.texture
  bool target_visib = false;             // "visib_fract" given
  Range visib_fract{0, 1};
  int visib_attempts = 20;
  RigPreset rig;
  // Props (props.h).
  bool bin_visible = true;  // "bin": {"visible"}: render the bin walls (prop 900)
  Eigen::Vector3f bin_color{0.20f, 0.35f, 0.60f};
  PersonOptions person;     // "person"
  FloorOptions floor;       // "floor"
  PlacesOptions places;     // generator "places": "places"
};

// Strict reading (see the schema above); throw SceneError.
ScenePreset LoadPreset(const std::filesystem::path& path);
ScenePreset ParsePreset(const std::string& json_text, const std::string& source_name);
// A path (contains '/', ends in ".json" or names an existing file) is loaded as is; a
// bare name resolves to AssetsDir()/"scenes"/NAME.json. Unknown names throw SceneError
// listing the available presets.
ScenePreset FindPreset(const std::string& name_or_path);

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
