#pragma once
// Props: the non-target geometry generators put into scenes, built from primitives --
// the walls of a bin, a walking person (paper 004), the shop floor under the table, and
// the indoor places of paper 001 (corridor walls, floor, ceiling, doors, cabinets and
// the textured wall posters that identify each place).
//
// Props are ordinary models with ids in [kFirstPropId, kLastPropId]. They are a pure
// function of the preset (not of the scene seed), so every scene of a run shares one
// mesh per prop id and the dataset's models/ holds it. Whoever renders generated scenes
// adds them to the model library first; GenerateScene throws a SceneError naming the
// missing id otherwise:
//
//   const ScenePreset preset = FindPreset("shopfloor");
//   ModelLibrary lib = ModelLibrary::Default();
//   AddPropModels(preset, &lib);                      // no-op for presets without props
//   Scene s = GenerateScene(preset, lib, seed);
//
// Prop instances always have is_target = false: they are in the ground truth (gt_id,
// masks, visib_fract) as distractors and never in test_targets. Their meshes are given
// directly in the world frame (instance pose identity) except the person, whose frame
// is at the feet, x forward, z up.
//
// Ids (fixed; datasets depend on them):
//   900 bin walls            901 corridor shell (walls, ceiling, doors, cabinets)
//   902 shop floor + table legs
//   910 + k person at gait phase k (k < kPersonPhases)
//   920 + k poster of place k (k < kMaxPlaces)
#include <vector>

#include "models/mesh.h"
#include "models/model_library.h"
#include "scenes/generators.h"

namespace testbed {

constexpr int kFirstPropId = 900;
constexpr int kLastPropId = 999;
constexpr int kBinPropId = 900;
constexpr int kCorridorPropId = 901;
constexpr int kFloorPropId = 902;
constexpr int kFirstPersonPropId = 910;
constexpr int kPersonPhases = 8;
constexpr int kFirstPosterPropId = 920;
constexpr int kMaxPlaces = 40;

inline bool IsPropId(int id) { return id >= kFirstPropId && id <= kLastPropId; }

// The prop models `preset` needs (empty for none), ascending id.
std::vector<Model> PropModels(const ScenePreset& preset);
std::vector<int> PropIds(const ScenePreset& preset);
// Adds PropModels(preset) to `library`; a prop id already there is left as it is.
void AddPropModels(const ScenePreset& preset, ModelLibrary* library);

// The bin's four walls as rendered (world frame): inner faces at |x| = size_x / 2,
// |y| = size_y / 2, exactly where the physics walls have theirs; `bin_wall_thickness`
// thick, from z = 0 to bin_height. The table top is the bin's floor (as in physics).
Mesh BinWallsMesh(const SettleOptions& bin);

// A person built from boxes and cylinders (torso, head, arms, legs), feet at z = 0,
// facing +x, `height` tall; `phase` in [0, 1) is the gait phase (legs and arms swing
// +-25 deg, opposite).
Mesh PersonMesh(double height, double phase);

// The corridor of a places preset: where each place's poster hangs and the camera
// stations in front of it. World frame: floor z = 0 (the support plane), corridor along
// x, |x| <= length / 2, |y| <= width / 2.
struct PlaceGeometry {
  Eigen::Vector3d poster_centre;  // metres, world
  Eigen::Vector3d normal;         // unit, horizontal, from the wall into the corridor
  Eigen::Vector3d along;          // unit, horizontal, along the wall (normal x along = z)
};
struct CorridorGeometry {
  std::vector<PlaceGeometry> places;
  // Cabinet tops where objects may stand: centre (z = top height) and half sizes.
  std::vector<Eigen::Vector3d> cabinet_tops;
  std::vector<Eigen::Vector2d> cabinet_half_sizes;
};
CorridorGeometry CorridorLayout(const PlacesOptions& options);

}  // namespace testbed

namespace testbed {

// The scene of generator "places" (GenerateScene calls it; props must be in `library`).
Scene GeneratePlacesScene(const ScenePreset& preset, const ModelLibrary& library,
                          std::uint64_t scene_seed, std::vector<std::string>* warnings);

}  // namespace testbed
