#pragma once
// What one camera sees of a scene (SensorImage, a detector may look at it) and what
// the simulator knows about it (FrameGroundTruth, only eval and dataset writers may).
//
// In memory: depth CV_32F metres (0 = invalid, z along the optical axis), colour
// CV_8UC3 in BGR order (OpenCV's), instance ids CV_16U (0 = background or support
// plane, k + 1 = scene.instances[k]), normals CV_32FC3 unit vectors in the camera frame,
// object coordinates CV_32FC3 metres in the hit object's frame.
#include <Eigen/Geometry>
#include <array>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "scenes/scene.h"

namespace testbed {

// Everything a real sensor would deliver: no ground truth.
struct SensorImage {
  std::string camera;  // CameraSpec::name
  CameraIntrinsics intrinsics;
  Eigen::Isometry3d world_from_cam = Eigen::Isometry3d::Identity();
  double timestamp_s = 0;
  cv::Mat color;  // CV_8UC3 BGR, or empty
  cv::Mat depth;  // CV_32F metres, or empty
};

// Exact ground truth of one instance in one frame (BOP scene_gt / scene_gt_info).
struct InstanceGt {
  int gt_id = 0;   // index in Scene::instances
  int obj_id = 0;
  bool is_target = true;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  int px_count_all = 0;    // amodal silhouette on the 3W x 3H canvas centred on the image
  int px_count_valid = 0;  // amodal pixels inside the image with valid depth
  int px_count_visib = 0;  // pixels where this instance is the first hit (and depth valid)
  double visib_fract = 0;  // px_count_visib / px_count_all (0 when px_count_all is 0)
  std::array<int, 4> bbox_obj{-1, -1, -1, -1};    // amodal [x, y, w], w = xmax - xmin
  std::array<int, 4> bbox_visib{-1, -1, -1, -1};  // visible part, same convention
  cv::Mat mask;        // CV_8U 0/255, image size: amodal silhouette inside the image
  cv::Mat mask_visib;  // CV_8U 0/255, image size: visible pixels
};

struct FrameGroundTruth {
  cv::Mat instance_ids;   // CV_16U
  cv::Mat normals;        // CV_32FC3, or empty
  cv::Mat object_coords;  // CV_32FC3, or empty
  // CV_32F near-IR reflectance of the first hit (Material::ir_reflectance, else the
  // albedo's linear luminance), independent of the scene's lights; 0 on a miss; or empty.
  cv::Mat ir_reflectance;
  std::vector<InstanceGt> instances;  // one per scene instance, in scene order
};

struct Frame {
  SensorImage image;
  FrameGroundTruth gt;
};

}  // namespace testbed
