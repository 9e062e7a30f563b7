#pragma once
// Pinhole camera maths: intrinsics, projection of camera-frame points to pixels and
// unprojection of pixels with a depth back to camera-frame points.
//
// OpenCV convention: camera x right, y down, z forward (metres); pixel (u, v) has its
// centre at image coordinates (u, v), so
//   Project(p)        = (fx * p.x / p.z + cx, fy * p.y / p.z + cy)
//   Unproject(px, z)  = ((u - cx) / fx * z, (v - cy) / fy * z, z)
// and Project(Unproject(px, z)) == px up to rounding for any z > 0. The operations run
// in exactly this order (callers rely on bit-identical results); Unproject with a float
// depth rounds each ray coordinate to float before multiplying by z, as float clouds
// built from CV_32F depth images do. Distortion is not modelled here (sim/lens.h).
//
//   CameraIntrinsics k;                                    // 640 x 480, f 525
//   const Eigen::Vector2d px = k.Project(p_in_cam);       // p_in_cam.z() > 0
//   const Eigen::Vector3d p = k.Unproject(px, depth_m);
#include <Eigen/Core>
#include <string>

namespace testbed {

// Pinhole intrinsics of an image of width x height pixels. Pixel (u, v) has its
// centre at image coordinates (u, v) (OpenCV convention), so the ray of pixel (u, v)
// is ((u - cx) / fx, (v - cy) / fy, 1) in the camera frame.
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 525, fy = 525;  // pixels
  double cx = 319.5, cy = 239.5;
  Eigen::Matrix3d K() const;
  bool IsValid(std::string* error) const;

  // Pixel of the camera-frame point `p_in_cam` (metres, p_in_cam.z() != 0; the caller
  // checks z > 0 where points may lie behind the camera).
  Eigen::Vector2d Project(const Eigen::Vector3d& p_in_cam) const {
    return Eigen::Vector2d(fx * p_in_cam.x() / p_in_cam.z() + cx, fy * p_in_cam.y() / p_in_cam.z() + cy);
  }
  // The camera-frame point (metres) at depth `z_m` along the optical axis on the ray of
  // `pixel`.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double z_m) const {
    return Eigen::Vector3d((pixel.x() - cx) / fx * z_m, (pixel.y() - cy) / fy * z_m, z_m);
  }
  // The same in float (a CV_32F depth): the ray's x, y are rounded to float, then scaled.
  Eigen::Vector3f Unproject(const Eigen::Vector2d& pixel, float z_m) const {
    return Eigen::Vector3f(static_cast<float>((pixel.x() - cx) / fx) * z_m,
                           static_cast<float>((pixel.y() - cy) / fy) * z_m, z_m);
  }
  // The ray of `pixel` with z = 1 (not normalised).
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const { return Unproject(pixel, 1.0); }
};

// Exact (bitwise) equality of every field.
bool operator==(const CameraIntrinsics& a, const CameraIntrinsics& b);

}  // namespace testbed
