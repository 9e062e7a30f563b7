#pragma once
// The 2D detection to 6D (paper 000, IV-D): the view's in-plane rotation (from the affine
// homography) turns the view's pose about the optical axis, the view's optical axis is
// turned onto the ray of the detection's centre, and the depth comes from the scene's
// depth at the object's mapped pixels (median of scene depth minus view depth at the same
// object points, so the model's point cloud is overlaid on the matched scene points).
#include <Eigen/Geometry>
#include <array>
#include <optional>

#include <opencv2/core/mat.hpp>

#include "core/camera.h"
#include "detectors/edgelets/model.h"

namespace testbed::edgelets {

struct PlacementOptions {
  int min_samples = 10;         // mapped object pixels with valid scene depth
  double max_offset_m = 0.5;    // |scene - view depth| beyond this is another surface
  // Not in the paper: ICP (PCL) of the view's object points onto the scene's points
  // under the detection, from the placed pose (0 iterations: off).
  int icp_iterations = 30;
  double icp_max_distance_m = 0.02;
};

// nullopt when the scene has too few valid depths under the object.
std::optional<Eigen::Isometry3d> PlaceInDepth(const ViewPose& view, const Eigen::Matrix<double, 2, 3>& affine,
                                              const cv::Mat& depth, const CameraIntrinsics& k,
                                              const PlacementOptions& options);
// ICP refinement of `cam_from_obj` (the view's points_obj onto the scene's depth points
// inside `box` [x, y, w, h] and within icp_max_distance_m x 5 of the placed depth range);
// returns the input when ICP does not converge.
Eigen::Isometry3d RefineByIcp(const ViewPose& view, const Eigen::Isometry3d& cam_from_obj, const cv::Mat& depth,
                              const CameraIntrinsics& k, const std::array<double, 4>& box,
                              const PlacementOptions& options);
// Without depth: the distance from the affine scale (z_view / scale).
Eigen::Isometry3d PlaceByScale(const ViewPose& view, const Eigen::Matrix<double, 2, 3>& affine,
                               const CameraIntrinsics& k);

}  // namespace testbed::edgelets
