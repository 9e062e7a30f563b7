#include "sim/depth_cloud.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace testbed {
namespace {

const Eigen::Vector3f kNaN3 = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());

// The normal at (u, v) from the points left / right and above / below (central
// differences, one-sided where a neighbour is missing or across a depth edge), oriented
// towards `eye` (the camera centre in the cloud's frame); NaN without two directions.
Eigen::Vector3f NormalAt(const OrganizedCloud& c, const cv::Mat& depth, int u, int v, double max_jump,
                         const Eigen::Vector3f& eye) {
  const float z = depth.at<float>(v, u);
  auto usable = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= c.width || y >= c.height || !c.Valid(x, y)) return false;
    return std::abs(depth.at<float>(y, x) - z) <= max_jump;
  };
  auto difference = [&](int dx, int dy, Eigen::Vector3f* d) {
    const bool fwd = usable(u + dx, v + dy), back = usable(u - dx, v - dy);
    if (!fwd && !back) return false;
    const Eigen::Vector3f& a = fwd ? c.Point(u + dx, v + dy) : c.Point(u, v);
    const Eigen::Vector3f& b = back ? c.Point(u - dx, v - dy) : c.Point(u, v);
    *d = a - b;
    return true;
  };
  Eigen::Vector3f du, dv;
  if (!difference(1, 0, &du) || !difference(0, 1, &dv)) return kNaN3;
  Eigen::Vector3f n = du.cross(dv);
  const float len = n.norm();
  if (!(len > 0)) return kNaN3;
  n /= len;
  if (n.dot(eye - c.Point(u, v)) < 0) n = -n;
  return n;
}

}  // namespace

OrganizedCloud DepthToCloud(const cv::Mat& depth, const CameraIntrinsics& k,
                            const Eigen::Isometry3d& target_from_cam, const DepthCloudOptions& o) {
  if (depth.type() != CV_32F) throw std::invalid_argument("DepthToCloud: depth must be CV_32F metres");
  OrganizedCloud c;
  c.width = depth.cols;
  c.height = depth.rows;
  c.points.assign(static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height), kNaN3);
  const bool identity = target_from_cam.matrix() == Eigen::Matrix4d::Identity();
  const Eigen::Matrix3f R = target_from_cam.linear().cast<float>();
  const Eigen::Vector3f t = target_from_cam.translation().cast<float>();
  for (int v = 0; v < depth.rows; ++v) {
    const float* row = depth.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      const float z = row[u];
      if (!(z > 0)) continue;
      const Eigen::Vector3f p = k.Unproject(Eigen::Vector2d(u, v), z);
      c.points[c.Index(u, v)] = identity ? p : Eigen::Vector3f(R * p + t);
    }
  }
  if (!o.normals) return c;
  c.normals.assign(c.points.size(), kNaN3);
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      if (c.Valid(u, v)) c.normals[c.Index(u, v)] = NormalAt(c, depth, u, v, o.max_depth_jump_m, t);
    }
  }
  return c;
}

OrganizedCloud DepthToCloud(const SensorImage& image, const DepthCloudOptions& o) {
  const Eigen::Isometry3d target_from_cam =
      o.frame == DepthCloudOptions::Frame::kWorld ? image.world_from_cam : Eigen::Isometry3d::Identity();
  return DepthToCloud(image.depth, image.intrinsics, target_from_cam, o);
}

}  // namespace testbed
