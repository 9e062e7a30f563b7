#pragma once
// Camera rigs and paths: deterministic sets of world_from_cam poses (OpenCV camera
// frame, LookAt with world z up) for the papers' capture protocols.
//
//   std::vector<Eigen::Isometry3d> v = QuarterSphereRig(QuarterSphereOptions{});  // 002
//   RandomStream rng(seed);
//   auto path = SmoothTrajectory(rng, TrajectoryOptions{});                        // 000
//
// Angles: "azimuth" is measured around world z from +x towards +y, "elevation" above the
// horizontal plane through the target (90 = straight down), both in degrees; distances
// are eye-to-target in metres. A preset selects a rig with its "rig" field
// (generators.h) and the generator turns every pose into one camera view{k}.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/random.h"

namespace testbed {

// Paper 002 (Mian-style quarter sphere): `rows` elevations spread evenly over
// [elevation_min_deg, elevation_max_deg] with views_per_row[r] views each, spread
// evenly over [azimuth_min_deg, azimuth_max_deg] (all relative to front_azimuth_deg).
// Rows alternate between including the azimuth end points (even rows) and sitting in
// the gaps (odd rows) so that the views cover the quarter sphere evenly. The default is
// the paper's 11 views: 6 at 0 deg (-90, -54, ..., 90) and 5 at 45 deg (-72, ..., 72),
// 0.8 m from the scene centre.
struct QuarterSphereOptions {
  double distance_m = 0.8;  // eye to target
  double azimuth_min_deg = -90, azimuth_max_deg = 90;
  double elevation_min_deg = 0, elevation_max_deg = 45;
  std::vector<int> views_per_row{6, 5};
  double front_azimuth_deg = 0;  // world azimuth of horizontal angle 0
  Eigen::Vector3d target{0, 0, 0};
  bool IsValid(std::string* error) const;
};
std::vector<Eigen::Isometry3d> QuarterSphereRig(const QuarterSphereOptions& options);
// The (horizontal, vertical) angles in degrees of each view of QuarterSphereRig, in order.
std::vector<Eigen::Vector2d> QuarterSphereAngles(const QuarterSphereOptions& options);

// Paper 003's turntable: the object stands on a board that turns by 360 / views degrees
// between images; equivalently (same object-camera poses) the camera circles the board
// at a fixed distance and elevation, which is what this returns. (Lights stay fixed in
// the world, so shading differs from a real turntable where they turn with the camera.)
struct TurntableOptions {
  int views = 36;
  double distance_m = 1.0;  // eye to target
  double elevation_deg = 30;
  double start_azimuth_deg = 0;
  Eigen::Vector3d target{0, 0, 0};
  bool IsValid(std::string* error) const;
};
std::vector<Eigen::Isometry3d> TurntableRig(const TurntableOptions& options);

// Paper 000's video: `frames` poses along a smooth closed path. `keyframes` random
// look-at keys (eye from distance / elevation / azimuth ranges drawn in that order per
// key, azimuth increasing by a random step so the camera sweeps around; target jittered
// by +-target_jitter in x, y) are joined by a centripetal Catmull-Rom spline through
// eye and target positions; every frame is LookAt(eye(t), target(t)).
struct TrajectoryOptions {
  int frames = 300;
  int keyframes = 6;
  double distance_min = 0.6, distance_max = 1.0;
  double elevation_min_deg = 30, elevation_max_deg = 70;
  double azimuth_start_deg = 0;
  double azimuth_sweep_deg = 180;  // total azimuth covered by the path
  double target_jitter = 0.05;     // metres
  bool IsValid(std::string* error) const;
};
std::vector<Eigen::Isometry3d> SmoothTrajectory(RandomStream& rng, const TrajectoryOptions& options);

// Paper 004's shop floor: `cameras` (4) mounted at the corners of a size_x x size_y
// (8 x 5 m) area at `mount_height` above the table top (world z = 0 is the table top,
// the floor is at -table_height), all looking at the table centre.
struct ShopFloorOptions {
  int cameras = 4;
  double size_x = 8.0, size_y = 5.0;
  double mount_height = 1.8;  // above the table top (2.55 m above the floor)
  double table_height = 0.75;
  bool IsValid(std::string* error) const;
};
std::vector<Eigen::Isometry3d> ShopFloorRig(const ShopFloorOptions& options);

// Horizontal angle (deg, around z from +x) and elevation (deg) of a camera's eye seen
// from `target`, and its distance (m). For tests and statistics.
struct ViewAngles {
  double azimuth_deg = 0, elevation_deg = 0, distance = 0;
};
ViewAngles AnglesOf(const Eigen::Isometry3d& world_from_cam, const Eigen::Vector3d& target);

}  // namespace testbed
