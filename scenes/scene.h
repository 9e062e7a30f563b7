#pragma once
// Scene description: what is where, how it is lit, and which cameras look at it.
//
// A Scene is plain data (world frame: metres, right-handed, z up, table top at z = 0).
// It is what a scene JSON file holds (scene_io.h) and what generators (generators.h)
// produce; sim/ renders it. Cameras use the OpenCV convention (x right, y down, z
// forward) and carry their own intrinsics and `world_from_cam`.
//
//   Scene s = LoadScene("assets/scenes/tabletop_basic.json");   // throws on bad input
//   s.instances.push_back({3, world_from_obj});
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/camera.h"

namespace testbed {

struct CameraSpec {
  std::string name = "cam0";      // unique in the rig; names the BOP split suffix later
  std::string sensor = "ideal";   // sensor model preset name ("ideal" = exact depth)
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  double min_depth_m = 0.05;  // nearer surfaces are invalid
  double max_depth_m = 10.0;  // farther surfaces are invalid
  // Time step of a moving scene (ObjectInstance::track): the camera sees SceneAtFrame(
  // scene, frame). 0 for static scenes; scene files omit it when 0.
  int frame = 0;
};

// One time step of a moving instance: its model (e.g. a walking person's gait phase)
// and pose.
struct InstanceKey {
  int obj_id = 0;
  Eigen::Isometry3d world_from_obj = Eigen::Isometry3d::Identity();
};

struct ObjectInstance {
  int obj_id = 0;  // model library id
  Eigen::Isometry3d world_from_obj = Eigen::Isometry3d::Identity();
  bool is_target = true;  // false: a distractor (rendered, but not a detection target)
  // Empty: static. Else the instance moves: at time step f it is track[min(f, size-1)]
  // (obj_id and world_from_obj above are the step-0 key, kept equal to track[0]).
  std::vector<InstanceKey> track;
};

// A rectangle in the plane z = 0 centred on the world origin, drawn with a texture.
struct SupportPlane {
  bool enabled = true;
  double size_x = 1.2, size_y = 0.8;  // metres
  // Procedural texture name ("wood", "checker", "plain", "noise") or an image file path.
  std::string texture = "wood";
  Eigen::Vector3f color{0.55f, 0.42f, 0.30f};  // sRGB [0,1], tints the texture
  double texture_scale = 0.5;  // metres per texture repeat
};

struct Light {
  enum class Type { kDirectional, kPoint };
  Type type = Type::kDirectional;
  Eigen::Vector3d direction{0.3, 0.2, -1.0};  // directional: the way light travels (world)
  Eigen::Vector3d position{0, 0, 2};          // point: world position, metres
  double intensity = 0.8;                     // multiplies albedo * cos(theta)
};

struct Scene {
  std::string name;
  std::vector<ObjectInstance> instances;  // gt_id order in BOP files
  SupportPlane support;
  Eigen::Vector3f background{0.35f, 0.37f, 0.40f};  // sRGB colour of rays that hit nothing
  std::vector<Light> lights{Light{}};
  double ambient = 0.3;
  bool shadows = false;  // cast shadow rays towards each light
  std::vector<CameraSpec> cameras;
  // Checks ids > 0, camera names unique, intrinsics valid, rotations orthonormal.
  bool IsValid(std::string* error) const;
};

// The static scene a camera of time step `frame` sees: every moving instance replaced by
// its key of that step (tracks dropped), cameras kept. Instance order (gt_id) unchanged.
Scene SceneAtFrame(const Scene& scene, int frame);
// True if some instance has a track.
bool HasMotion(const Scene& scene);

// Builds a world_from_cam looking from `eye` at `target` with world `up` (z by default);
// the camera y axis points down in the image as OpenCV wants.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

// Exact (bitwise on every double / float) equality, e.g. for JSON round trips and for
// checking that a sharded run equals the unsharded one. Lights compare every field
// (direction and position) whatever their type.
bool operator==(const CameraSpec& a, const CameraSpec& b);
bool operator==(const InstanceKey& a, const InstanceKey& b);
bool operator==(const ObjectInstance& a, const ObjectInstance& b);
bool operator==(const SupportPlane& a, const SupportPlane& b);
bool operator==(const Light& a, const Light& b);
bool operator==(const Scene& a, const Scene& b);
inline bool operator!=(const Scene& a, const Scene& b) { return !(a == b); }

}  // namespace testbed
