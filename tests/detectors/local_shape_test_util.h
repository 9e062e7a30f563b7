#pragma once
// Shared by the local-shape tests: one or more objects upright on a table, a camera on
// paper 002's quarter sphere (0.8 m), the preset's 640 x 480 intrinsics, ideal depth.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "detectors/capture.h"
#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/renderer.h"

namespace testbed {
namespace local_shape_test {

inline ObjectInstance Upright(int obj_id, double x, double y, double yaw_deg) {
  ObjectInstance in;
  in.obj_id = obj_id;
  in.world_from_obj = Eigen::Isometry3d::Identity();
  in.world_from_obj.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  in.world_from_obj.translation() = Eigen::Vector3d(x, y, 0);
  return in;
}

inline Scene TableScene(const std::vector<ObjectInstance>& instances, double elevation_deg, double azimuth_deg,
                        const Eigen::Vector3d& target) {
  Scene s;
  s.name = "local_shape_test";
  s.instances = instances;
  s.support.enabled = true;
  s.ambient = 0.3;
  Light l;
  l.direction = Eigen::Vector3d(0.0, 0.3, -1.0).normalized();
  l.intensity = 0.8;
  s.lights = {l};
  CameraSpec cam;
  cam.name = "cam0";
  cam.intrinsics.width = 640;
  cam.intrinsics.height = 480;
  cam.intrinsics.fx = cam.intrinsics.fy = 600;
  cam.intrinsics.cx = 319.5;
  cam.intrinsics.cy = 239.5;
  const double el = elevation_deg * M_PI / 180, az = azimuth_deg * M_PI / 180;
  const Eigen::Vector3d eye =
      target + 0.8 * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  cam.world_from_cam = LookAt(eye, target);
  s.cameras = {cam};
  return s;
}

inline Eigen::Isometry3d CamFromObj(const Scene& s, int k) {
  return s.cameras[0].world_from_cam.inverse() * s.instances[static_cast<size_t>(k)].world_from_obj;
}

inline double RotationErrorDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / M_PI;
}

}  // namespace local_shape_test
}  // namespace testbed
