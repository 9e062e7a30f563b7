#include "detectors/edgelets/placement.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <pcl/console/print.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

namespace testbed::edgelets {
namespace {

using Affine2 = Eigen::Matrix<double, 2, 3>;

// Rotation of the view about the optical axis by the affine map's in-plane angle, then
// the axis onto the ray through the detection's centre; translation puts the box centre at
// depth z on that ray.
Eigen::Isometry3d Place(const ViewPose& view, const Affine2& h, const CameraIntrinsics& k, double centre_z) {
  const double gamma = std::atan2(h(1, 0) - h(0, 1), h(0, 0) + h(1, 1));
  const Eigen::Vector2d c = h.leftCols<2>() * view.centre_px + h.col(2);
  const Eigen::Vector3d ray_view = k.Ray(view.centre_px).normalized();
  const Eigen::Vector3d ray_test = k.Ray(c).normalized();
  const Eigen::Matrix3d r_inplane = Eigen::AngleAxisd(gamma, ray_view).toRotationMatrix();
  const Eigen::Matrix3d r_align = Eigen::Quaterniond::FromTwoVectors(ray_view, ray_test).toRotationMatrix();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = r_align * r_inplane * view.cam_from_obj.linear();
  const Eigen::Vector3d centre_cam = k.Unproject(c, centre_z);
  out.translation() = centre_cam - out.linear() * view.centre_in_obj;
  return out;
}

}  // namespace

std::optional<Eigen::Isometry3d> PlaceInDepth(const ViewPose& view, const Affine2& h, const cv::Mat& depth,
                                              const CameraIntrinsics& k, const PlacementOptions& o) {
  if (depth.empty()) return std::nullopt;
  std::vector<double> offsets;
  for (std::size_t i = 0; i < view.sample_px.size(); ++i) {
    const Eigen::Vector2d q = h.leftCols<2>() * view.sample_px[i] + h.col(2);
    const int u = static_cast<int>(std::lround(q.x())), v = static_cast<int>(std::lround(q.y()));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    const float z = depth.at<float>(v, u);
    if (!(z > 0)) continue;
    const double off = z - view.sample_depth_m[i];
    offsets.push_back(off);
  }
  if (static_cast<int>(offsets.size()) < o.min_samples) return std::nullopt;
  // Median: samples that fall beside the object (background, occluders) are outliers.
  std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 2, offsets.end());
  const double off = offsets[offsets.size() / 2];
  const double z_view = (view.cam_from_obj * view.centre_in_obj).z();
  if (std::abs(off) > o.max_offset_m + z_view) return std::nullopt;
  return Place(view, h, k, z_view + off);
}

Eigen::Isometry3d RefineByIcp(const ViewPose& view, const Eigen::Isometry3d& cam_from_obj, const cv::Mat& depth,
                              const CameraIntrinsics& k, const std::array<double, 4>& box, const PlacementOptions& o) {
  if (o.icp_iterations <= 0 || depth.empty() || view.points_obj.size() < 10) return cam_from_obj;
  pcl::PointCloud<pcl::PointXYZ>::Ptr src(new pcl::PointCloud<pcl::PointXYZ>), dst(new pcl::PointCloud<pcl::PointXYZ>);
  double zmin = 1e9, zmax = -1e9;
  for (const Eigen::Vector3f& p : view.points_obj) {
    src->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    const double z = (cam_from_obj * p.cast<double>()).z();
    zmin = std::min(zmin, z), zmax = std::max(zmax, z);
  }
  const double slack = 5 * o.icp_max_distance_m;
  const int x0 = std::max(0, static_cast<int>(box[0])), y0 = std::max(0, static_cast<int>(box[1]));
  const int x1 = std::min(depth.cols, static_cast<int>(box[0] + box[2])), y1 = std::min(depth.rows, static_cast<int>(box[1] + box[3]));
  const int step = std::max(1, static_cast<int>(std::sqrt(double(x1 - x0) * (y1 - y0) / 800.0)));
  for (int v = y0; v < y1; v += step) {
    for (int u = x0; u < x1; u += step) {
      const float z = depth.at<float>(v, u);
      if (!(z > 0) || z < zmin - slack || z > zmax + slack) continue;
      const Eigen::Vector3d p = k.Unproject(Eigen::Vector2d(u, v), double(z));
      dst->push_back(pcl::PointXYZ(float(p.x()), float(p.y()), float(p.z())));
    }
  }
  if (dst->size() < 10) return cam_from_obj;
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // "not enough correspondences" is a normal result
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputSource(src);
  icp.setInputTarget(dst);
  icp.setMaxCorrespondenceDistance(o.icp_max_distance_m);
  icp.setMaximumIterations(o.icp_iterations);
  pcl::PointCloud<pcl::PointXYZ> aligned;
  icp.align(aligned, cam_from_obj.matrix().cast<float>());
  if (!icp.hasConverged()) return cam_from_obj;
  Eigen::Isometry3d out;
  out.matrix() = icp.getFinalTransformation().cast<double>();
  // Keep the rotation orthonormal after the float round trip.
  out.linear() = Eigen::Quaterniond(out.linear()).normalized().toRotationMatrix();
  return out;
}

Eigen::Isometry3d PlaceByScale(const ViewPose& view, const Affine2& h, const CameraIntrinsics& k) {
  const double scale = std::sqrt(std::max(1e-9, h.leftCols<2>().determinant()));
  const double z_view = (view.cam_from_obj * view.centre_in_obj).z();
  return Place(view, h, k, z_view / scale);
}

}  // namespace testbed::edgelets
