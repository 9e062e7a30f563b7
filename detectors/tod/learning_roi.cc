#include "detectors/tod/learning_roi.h"

#include <cmath>

#include <opencv2/imgproc.hpp>
#include <pcl/filters/crop_box.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace testbed::tod_learning {

cv::Mat RegionOfInterestMask(const std::vector<Eigen::Vector3f>& points_in_cam,
                             const Eigen::Isometry3d& cam_from_board,
                             const CameraIntrinsics& k, const RoiOptions& o) {
  cv::Mat mask = cv::Mat::zeros(k.height, k.width, CV_8U);
  if (points_in_cam.empty()) return mask;
  // The cloud in board coordinates.
  const Eigen::Isometry3f board_from_cam = cam_from_board.inverse().cast<float>();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points_in_cam.size());
  for (const Eigen::Vector3f& p : points_in_cam) {
    const Eigen::Vector3f q = board_from_cam * p;
    cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  }
  // Box pass-through filter above the board around the object.
  pcl::CropBox<pcl::PointXYZ> crop;
  crop.setInputCloud(cloud);
  crop.setMin(Eigen::Vector4f(static_cast<float>(o.box_min.x()), static_cast<float>(o.box_min.y()),
                              static_cast<float>(o.box_min.z()), 1.f));
  crop.setMax(Eigen::Vector4f(static_cast<float>(o.box_max.x()), static_cast<float>(o.box_max.y()),
                              static_cast<float>(o.box_max.z()), 1.f));
  pcl::PointCloud<pcl::PointXYZ>::Ptr inside(new pcl::PointCloud<pcl::PointXYZ>);
  crop.filter(*inside);
  if (inside->empty()) return mask;
  // Radius outlier removal (thesis: fewer than 20 neighbours within 2 cm go).
  pcl::PointCloud<pcl::PointXYZ> kept;
  if (o.min_neighbors > 0) {
    pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
    ror.setInputCloud(inside);
    ror.setRadiusSearch(o.radius_m);
    ror.setMinNeighborsInRadius(o.min_neighbors);
    ror.filter(kept);
  } else {
    kept = *inside;
  }
  // Project into the image.
  const Eigen::Isometry3f cam_from_board_f = cam_from_board.cast<float>();
  for (const pcl::PointXYZ& p : kept) {
    const Eigen::Vector3f c = cam_from_board_f * Eigen::Vector3f(p.x, p.y, p.z);
    if (!(c.z() > 0)) continue;
    const Eigen::Vector2d px = k.Project(c.cast<double>());
    const int u = static_cast<int>(std::lround(px.x()));
    const int v = static_cast<int>(std::lround(px.y()));
    if (u >= 0 && v >= 0 && u < k.width && v < k.height) mask.at<std::uint8_t>(v, u) = 255;
  }
  if (o.close_px > 1) {
    // Projected depth pixels are sparser than colour pixels: close the gaps, fill holes
    // the depth left (dropouts inside the object), then grow by the sensor's blur.
    const cv::Mat se =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(o.close_px, o.close_px));
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, se);
    // Holes where the sensor lost depth (dark print) inside the object's outline.
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    cv::drawContours(mask, contours, -1, cv::Scalar(255), cv::FILLED);
    cv::Mat small_se = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3));
    cv::dilate(mask, mask, small_se);
  }
  return mask;
}

}  // namespace testbed::tod_learning
