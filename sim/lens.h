#pragma once
// Lens distortion (OpenCV Brown-Conrady k1, k2, p1, p2, k3) and per-pixel ray tables.
//
// A distorted camera is rendered by casting, for every pixel, the ray whose distorted
// projection lands on that pixel. The inverse of the distortion is computed once per
// pixel (fixed-point iteration, as cv::undistortPoints) into a RayTable:
//
//   Distortion d = ParseDistortion(R"({"k1": 0.109, "k2": -0.240, "k3": -0.002})", "rgb");
//   RayTable rays = MakeRayTable(camera.intrinsics, d);        // built once per camera
//   Frame f = renderer.Render(camera, RenderOptions{}, rays);  // depth = z along each ray
//
// Normalised coordinates: (x, y) = ((u - cx) / fx, (v - cy) / fy) with z = 1.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "scenes/scene.h"
#include "sim/frame.h"

namespace testbed {

struct JsonCursor;  // core/json_reader.h

struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;  // OpenCV order (k1, k2, p1, p2, k3)
  bool IsZero() const;
};

// Strict parse of a JSON object {"k1": .., "k2": .., "p1": .., "p2": .., "k3": ..} (all
// optional numbers). Unknown keys, non-numbers, non-finite values: JsonError
// "WHERE: /key: constraint".
Distortion ParseDistortion(const std::string& json_object_text, const std::string& where);
// Same from a position in a parsed document (core/json_reader.h; errors name its path).
Distortion ParseDistortion(const JsonCursor& object);

// Undistorted normalised (x, y) -> distorted normalised coordinates (OpenCV's forward model).
Eigen::Vector2d DistortPoint(const Eigen::Vector2d& xy_undistorted, const Distortion& d);
// Inverse of DistortPoint by OpenCV's fixed-point iteration (cv::undistortPoints).
Eigen::Vector2d UndistortPoint(const Eigen::Vector2d& xy_distorted, const Distortion& d,
                               int iterations = 20);

// The distortion model extended beyond where it is invertible: the radial factor
// r_d = r (1 + k1 r^2 + k2 r^4 + k3 r^6) is used up to `radial_limit` (the first
// undistorted radius where dr_d/dr falls below 0.2, or 10) and continued linearly with
// that slope beyond it (tangential terms frozen at the limit). It equals DistortPoint
// wherever r <= radial_limit and is monotone in r, so it can be inverted everywhere;
// the amodal 3W x 3H ground-truth canvas uses it outside the image.
double DistortionRadialLimit(const Distortion& d);
Eigen::Vector2d DistortPointExtended(const Eigen::Vector2d& xy_undistorted,
                                     const Distortion& d, double radial_limit);
Eigen::Vector2d UndistortPointExtended(const Eigen::Vector2d& xy_distorted,
                                       const Distortion& d, double radial_limit);

// Per-pixel viewing rays of a distorted camera, in the camera frame with z = 1, row major.
struct RayTable {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> dirs;  // width * height, dirs[v * width + u]
  // What built the table (for the amodal canvas outside the image, see CanvasDir).
  CameraIntrinsics intrinsics;
  Distortion distortion;
  double radial_limit = 10.0;
  const Eigen::Vector3f& Dir(int u, int v) const {
    return dirs[static_cast<std::size_t>(v) * width + u];
  }
  // Ray of canvas pixel (u, v), which may lie outside the image (the 3W x 3H amodal
  // canvas): the table inside the image, UndistortPointExtended outside it.
  Eigen::Vector3f CanvasDir(int u, int v) const;
};

// Ray table of `intrinsics` with distortion `d`. With zero distortion the directions
// are bit-identical to the pinhole renderer's ((float(u) - cx) / fx in float).
RayTable MakeRayTable(const CameraIntrinsics& intrinsics, const Distortion& d);

}  // namespace testbed

// ---- Rolling shutter (first version). ----
namespace testbed {

class Renderer;
struct RenderOptions;

struct RollingShutterParams {
  // Row r is exposed at t = (r + 0.5) / H * readout_fraction, t in [0, 1] between the
  // two camera poses (lerp of the position, slerp of the rotation).
  double readout_fraction = 1.0;
  // Rows are rendered in bands of this many rows, each at the time of its centre row
  // (1 = exact per row; 4 fills Embree's 4x4 packets).
  int band_rows = 4;
};

// Renders `cam_t0` with its pose moving to cam_t1's pose during readout; objects are
// static (the renderer's current scene). Only cam_t0's pose differs from cam_t1's: the
// intrinsics, name and range come from cam_t0. `rays` (optional) gives distorted rays.
// Each band is a cropped camera (its rows, principal point shifted), so every pixel is
// an exact ray of its row's camera; depth is z in that row's camera frame.
// Ground truth: the frame's world_from_cam and every cam_from_obj refer to the pose at
// the centre row's time; ids, normals, object coordinates, mask_visib, px_count_visib,
// px_count_valid and the in-image amodal mask are assembled from the bands (exact under
// the rolling shutter); the out-of-image part of px_count_all and bbox_obj comes from a
// global-shutter render at the centre-row pose (there is no exposure time outside the
// image).
Frame RenderRollingShutter(const Renderer& renderer, const CameraSpec& cam_t0,
                           const CameraSpec& cam_t1, const RollingShutterParams& params,
                           const RenderOptions& options, const RayTable* rays = nullptr);

// Pose at t in [0, 1]: position lerp, rotation slerp.
Eigen::Isometry3d InterpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                  double t);

}  // namespace testbed
