#pragma once
// Scene presets: the JSON recipes for random scenes (assets/scenes/*.json with a
// "generator" key), read strictly into a ScenePreset that GenerateScene (generators.h)
// turns into Scenes.
//
//   ScenePreset p = FindPreset("tabletop_basic");   // assets/scenes/NAME.json or a path
//   ScenePreset q = ParsePreset(text, "mine.json");  // throws SceneError on bad input
//
// The preset file format (every key, its default and its constraint) is documented in
// assets/scenes/README.md. Errors are SceneError "FILE: /json/pointer: constraint".
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/random.h"
#include "scenes/physics.h"
#include "scenes/rigs.h"
#include "scenes/scene.h"
#include "scenes/scene_io.h"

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
  double min_depth_m = 0.05, max_depth_m = 10.0;  // default: the camera preset's
};

struct CameraPreset {
  std::string sensor = "ideal";
  CameraIntrinsics intrinsics;
  ViewRange view;
  double look_at_jitter = 0;  // metres
  double min_depth_m = 0.05, max_depth_m = 10.0;
  // Empty: one camera per view (named view{k}). Else one camera per view and rig sensor,
  // view-major: view0_{sensors[0].name}, view0_{sensors[1].name}, view1_..., each at
  // world_from_rig * cam_from_rig^-1 (world_from_rig = the view pose).
  std::vector<RigSensorPreset> rig_sensors;
};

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
  // When set, the displacement along the wall / in height is drawn from these instead of
  // +-offset (a number fixes it: Fig. 8's grid positions).
  std::optional<Range> offset_along, offset_height;
  double poster_width = 0.6, poster_height = 0.45, poster_centre_z = 1.45;  // metres
  int doors = 3;                // per wall
  int cabinets = 4;             // along the walls; objects stand on them
  std::uint64_t layout_seed = 1;  // corridor layout (shared by every scene of a run)
  Eigen::Vector3f wall_color{0.82f, 0.80f, 0.74f};
  // Poster print: "shapes" (25-45 flat shapes on white, 256 texels) or "dead_leaves" (a
  // printed natural-statistics image, props.cc DeadLeavesTexture, poster_texture_px texels).
  std::string poster_texture = "shapes";
  int poster_texture_px = 512;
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

// "grid_separation" (upright tabletop placement): any two items' footprints (ungrown
// bounding rectangles) keep at least `empty_cells` whole cells of a fixed xy grid
// between them: no cell one footprint touches lies within empty_cells cells (Chebyshev)
// of a cell the other touches. Models operators who place items for a detector that
// merges occupied cells of a fixed grid (paper 004: "items have to be separated by at
// least one empty voxel"). Applies on top of min_gap; cell_m 0 = off.
struct GridSeparation {
  double cell_m = 0;                              // cell side (paper 004: 0.1 m)
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // a cell corner (world xy, metres)
  int empty_cells = 1;
  bool Enabled() const { return cell_m > 0; }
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
  GridSeparation grid_separation;                          // "grid_separation"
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
  // Stress knobs (see the schema in assets/scenes/README.md).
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

// Strict reading (schema: assets/scenes/README.md); throw SceneError.
ScenePreset LoadPreset(const std::filesystem::path& path);
ScenePreset ParsePreset(const std::string& json_text, const std::string& source_name);
// A path (contains '/', ends in ".json" or names an existing file) is loaded as is; a
// bare name resolves to AssetsDir()/"scenes"/NAME.json. Unknown names throw SceneError
// listing the available presets.
ScenePreset FindPreset(const std::string& name_or_path);

}  // namespace testbed
