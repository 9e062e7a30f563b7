#pragma once
// Paper 001 III-B and III-C: FAST+3D salient points and plane-rectified descriptors, and
// the SIFT baseline of Table I. Every feature carries its pixel, its 3D point in the
// camera frame (from the depth image through sim/depth_cloud.h) and a 128-float
// descriptor (the SIFT gradient histogram, 4 x 4 cells x 8 orientations).
//
//   FAST+3D: cv::FAST on the grey image; a point is kept when the depth along both
//   diagonals of its omega_i x omega_i neighbourhood (omega_i from the depth-scale
//   function) stays within rho of the centre's depth: r = diagonal pixels that differ by
//   more than rho (or have no depth), diag = r / (2 omega_i + 1), kept if diag < tau.
//   Descriptor: RANSAC plane of the neighbourhood's points (PCL), PCA normal of the
//   inliers (eigenvector of the smallest eigenvalue), a perspective warp of the square
//   of the neighbourhood's metric size on that plane to a fronto-parallel patch_px x
//   patch_px patch (the rotation by alpha and gamma of Fig. 4: the patch axes are the
//   camera x axis and its normal-orthogonal complement projected on the plane), then
//   OpenCV's SIFT descriptor of the patch at its centre, no orientation assignment.
//
//   PlaceFeatures f = ExtractFast3d(image, Fast3dOptions{});
//   PlaceFeatures s = ExtractSift(image, 0);    // the baseline: cv::SIFT detect + describe
#include <Eigen/Geometry>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "detectors/fast3d/depth_scale.h"
#include "sim/depth_cloud.h"
#include "sim/frame.h"

namespace testbed::fast3d {

struct Fast3dOptions {
  int fast_threshold = 50;   // paper: 60 when training, 50 when testing
  double omega0_px = 25;     // reference neighbourhood side at depth0
  double depth0_mm = 1700;
  double rho_mm = 200;       // depth difference along the diagonals
  double tau = 0.2;          // fraction of failing diagonal pixels that discards a point
  DepthScaleFunction depth_scale;
  int patch_px = 25;         // rectified patch side
  double plane_inlier_m = 0.005;  // RANSAC plane distance threshold
  int plane_iterations = 50;
  int max_plane_points = 120;     // neighbourhood points sampled for the plane
};

// A planar neighbourhood: the plane through `centre` with unit `normal` (towards the
// camera) and the patch axes on it; `side_m` the metric side of the square patch.
struct PlanarNeighbourhood {
  Eigen::Vector3d centre, normal, axis_u, axis_v;
  double side_m = 0;
  int inliers = 0;
};

struct PlaceFeatures {
  std::vector<cv::Point2f> pixels;
  std::vector<Eigen::Vector3d> points_in_cam;  // metres
  cv::Mat descriptors;                          // CV_32F, one 128-float row per feature
  int fast_points = 0;                          // before the 3D check (FAST+3D), or SIFT keypoints
  int salient_points = 0;                       // after it
  double time_detect_s = 0, time_describe_s = 0;
};

// The diagonal test of III-B at pixel (u, v). `depth` CV_32F metres.
bool DiagonalsUniform(const cv::Mat& depth, int u, int v, int omega_px, double rho_m, double tau);
// FAST points kept by the 3D check, each with its neighbourhood side (pixels).
std::vector<cv::KeyPoint> DetectFast3d(const cv::Mat& gray, const cv::Mat& depth, const Fast3dOptions& o,
                                       int* fast_points = nullptr);
// False when the neighbourhood has too few points or no plane.
bool FitNeighbourhoodPlane(const OrganizedCloud& cloud, const CameraIntrinsics& k, const cv::Point2f& pixel,
                           int omega_px, const Fast3dOptions& o, PlanarNeighbourhood* out);
// The fronto-parallel patch_px x patch_px CV_8U patch of `n` (square side n.side_m).
cv::Mat RectifiedPatch(const cv::Mat& gray, const CameraIntrinsics& k, const PlanarNeighbourhood& n, int patch_px);
// OpenCV SIFT descriptors (rows, CV_32F N x 128) of square CV_8U patches of one size.
// Square patches of one size side by side on one 8-bit canvas, each inside a replicated
// border wide enough for the descriptor's window; `centres` are the patches' centre pixels.
struct PatchCanvas {
  cv::Mat image;
  std::vector<cv::Point> centres;
};
PatchCanvas LayOutPatches(const std::vector<cv::Mat>& patches);

cv::Mat SiftPatchDescriptors(const std::vector<cv::Mat>& patches);

PlaceFeatures ExtractFast3d(const SensorImage& image, const Fast3dOptions& o);
// Baseline: cv::SIFT (nfeatures 0 = all) with each keypoint's 3D point; keypoints without
// depth are dropped after description (counted in fast_points, not in salient_points).
PlaceFeatures ExtractSift(const SensorImage& image, int nfeatures);

}  // namespace testbed::fast3d
