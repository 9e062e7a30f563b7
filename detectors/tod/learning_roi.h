#pragma once
// Private to detectors/tod/learning.cc: TOD's region of interest (paper 003, 3.1): the
// depth cloud in board coordinates, a box pass-through filter (pcl::CropBox) around the
// object, radius outlier removal (pcl::RadiusOutlierRemoval), the surviving points
// projected into the colour image and closed / dilated into a mask. PCL stays in the .cc.
//
//   cv::Mat mask = RegionOfInterestMask(points_in_cam, cam_from_board, intrinsics, roi);
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "scenes/scene.h"

namespace testbed::tod_learning {

struct RoiOptions {
  Eigen::Vector3d box_min{-0.1, -0.1, 0.005}, box_max{0.1, 0.1, 0.3};  // board frame, m
  double radius_m = 0.02;
  int min_neighbors = 20;
  int close_px = 7;  // structuring element size of the closing and the final dilation
};

// points_in_cam: measured points in the camera frame of `intrinsics` (metres).
// Returns CV_8U 0/255 of intrinsics' size.
cv::Mat RegionOfInterestMask(const std::vector<Eigen::Vector3f>& points_in_cam,
                             const Eigen::Isometry3d& cam_from_board,
                             const CameraIntrinsics& intrinsics, const RoiOptions& options);

}  // namespace testbed::tod_learning
