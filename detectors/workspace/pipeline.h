#pragma once
// The stages of paper 004's pipeline between the sensors and the classifier, shared by
// Detect and by training (sharework_detector.cc, training.cc):
//   prefilter   one camera: foreground mask -> foreground points in the world (4.2)
//   segment     every camera's foreground points -> voxel grid -> ground projection ->
//               contours -> back-projection -> segments of >= min_segment_points (4.3)
//   describe    a segment's points -> descriptor(s) per multi-view strategy (5.2)
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "core/camera.h"
#include "detectors/workspace/classifier.h"
#include "detectors/workspace/voxel_segmentation.h"

namespace testbed::sharework {

// One camera's foreground at one time: points in the world with the pixel each came from.
struct ForegroundFrame {
  int rig_camera = 0;
  double stamp_s = 0;
  cv::Size size;
  std::vector<Eigen::Vector3f> points;  // world, metres
  std::vector<int> pixels;              // row-major pixel index per point
  int mask_pixels = 0;                  // foreground pixels before depth / ROI filtering
};

// Foreground pixels with valid depth, unprojected (CameraIntrinsics::Unproject) and moved
// to the world by world_from_cam; points outside the ROI box are dropped.
ForegroundFrame ForegroundPoints(const cv::Mat& foreground_mask, const cv::Mat& depth_m,
                                 const CameraIntrinsics& intrinsics, const Eigen::Isometry3d& world_from_cam,
                                 const SegmentationOptions& roi);

// The image rect the ROI box projects to (8 corners, + margin, clipped); the whole image
// when a corner is behind the camera. Background subtraction runs inside it only (the
// paper restricts processing to the ROIs).
cv::Rect ProjectedRoi(const SegmentationOptions& roi, const CameraIntrinsics& intrinsics,
                      const Eigen::Isometry3d& world_from_cam, int margin_px = 16);

// A segment: indices into the frames' points, per frame.
struct Segment {
  std::vector<std::vector<int>> members;  // members[f] = point indices of frames[f]
  int points = 0;
  Eigen::Vector3d centroid_m = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3f> Points(const std::vector<const ForegroundFrame*>& frames) const;
  std::vector<Eigen::Vector3f> PointsOf(const std::vector<const ForegroundFrame*>& frames, std::size_t f) const;
};

// The intermediate images of one SegmentFrames call (Fig. 8; the detector's debug_dir).
struct SegmentationDebug {
  cv::Mat ground, edges, closed, labels;
};

struct SegmentationTimes {
  double voxel_s = 0, projection_s = 0, contours_s = 0, backprojection_s = 0;
  int occupied_voxels = 0, contours = 0, outer_contours = 0, dropped_small = 0;
  int dropped_border = 0, dropped_ceiling = 0, dropped_floating = 0;  // SegmentationOptions' rejection rules
};

std::vector<Segment> SegmentFrames(const std::vector<const ForegroundFrame*>& frames, const SegmentationOptions& o,
                                   SegmentationTimes* times = nullptr, SegmentationDebug* debug = nullptr);

// The descriptors the strategy classifies: one (concat, concat_voxel) or one per frame
// with >= 3 points (fusion).
std::vector<std::vector<float>> DescribeSegment(const Segment& s, const std::vector<const ForegroundFrame*>& frames,
                                                MultiViewStrategy strategy, double leaf_m, std::uint64_t seed);

}  // namespace testbed::sharework
