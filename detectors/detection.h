#pragma once
// What a detector returns for one Capture. Each detection names the object and a
// confidence, and as far as the pipeline gets: the 6D pose, a 2D box, a mask, a 3D
// position. "Nothing detected" is an empty list, not an error.
#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace testbed {

struct Detection {
  int obj_id = 0;      // model library id (= BOP obj_id)
  double score = 0;    // higher = more confident; any real number
  std::optional<Eigen::Isometry3d> cam_from_obj;  // metres, camera `sensor`
  // [x, y, w, h] in pixels of the image of `sensor`, COCO convention: the box covers the
  // pixel area [x, x + w) x [y, y + h) (a one-pixel object has w = h = 1).
  std::optional<std::array<double, 4>> box;
  cv::Mat mask;  // CV_8U 0/255 of the image size, or empty
  std::optional<Eigen::Vector3d> world_position;  // metres, world frame (3D segment centre)
  std::string sensor;  // SensorImage::camera the detection refers to (empty = image 0)
  double time_s = -1;  // seconds since the capture's first timestamp when it was found; -1 unknown
};

struct Detections {
  std::vector<Detection> detections;
  bool stopped_at_budget = false;  // an anytime detector ran out of its time budget
};

}  // namespace testbed
