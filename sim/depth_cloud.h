#pragma once
// Depth image to point cloud: the organised cloud of a CV_32F depth image (metres along
// the optical axis, 0 = invalid), one point per pixel in row-major order, in the camera
// frame or any frame given by `target_from_cam` (e.g. world_from_cam), with per-pixel
// normals from neighbouring points.
//
// Points are computed in float exactly as CameraIntrinsics::Unproject(pixel, float z)
// (core/camera.h), then moved by the float rotation and translation of target_from_cam
// (skipped when it is the identity), so code that did the same by hand gets the same
// bits. Invalid pixels (depth not > 0: 0, negative, NaN) hold NaN points and normals.
//
//   const OrganizedCloud cloud = DepthToCloud(image, {DepthCloudOptions::Frame::kWorld});
//   if (cloud.Valid(u, v)) use(cloud.Point(u, v), cloud.Normal(u, v));
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "core/camera.h"
#include "sim/frame.h"

namespace testbed {

struct DepthCloudOptions {
  enum class Frame { kCamera, kWorld };
  // Only for DepthToCloud(const SensorImage&, ...): kWorld moves the points and normals by
  // the image's world_from_cam.
  Frame frame = Frame::kCamera;
  bool normals = true;
  // Neighbours whose depth differs from the pixel's by more than this do not take part
  // in its normal (depth edges); metres.
  double max_depth_jump_m = 0.05;
};

struct OrganizedCloud {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> points;   // width * height, row-major; NaN where invalid
  std::vector<Eigen::Vector3f> normals;  // unit, towards the camera; NaN where unknown;
                                         // empty when DepthCloudOptions::normals is off
  bool Valid(int u, int v) const { return !std::isnan(Point(u, v).z()); }
  const Eigen::Vector3f& Point(int u, int v) const { return points[Index(u, v)]; }
  const Eigen::Vector3f& Normal(int u, int v) const { return normals[Index(u, v)]; }
  std::size_t Index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
  }
};

// `depth` CV_32F metres of `intrinsics.width` x `intrinsics.height` (any size is taken
// as it is: pixel (u, v) unprojects with `intrinsics`). Throws std::invalid_argument on
// another type.
OrganizedCloud DepthToCloud(const cv::Mat& depth, const CameraIntrinsics& intrinsics,
                            const Eigen::Isometry3d& target_from_cam = Eigen::Isometry3d::Identity(),
                            const DepthCloudOptions& options = {});
// The cloud of a sensor image's depth, in its camera or the world frame (options.frame).
OrganizedCloud DepthToCloud(const SensorImage& image, const DepthCloudOptions& options = {});

}  // namespace testbed
