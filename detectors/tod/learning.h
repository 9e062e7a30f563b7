#pragma once
// TOD learning (paper 003, section 3.1 / 4.1): how the modelbase's training views are
// obtained. As in the thesis, each template object stands on a board carrying two
// chessboard fiducials and is rotated in front of a simulated Kinect v1 (about 1 m away,
// 60-70 views, 1280 x 1024 colour and 640 x 480 depth). The object pose in each view
// comes from the fiducials (OpenCV chessboard detection + solvePnP, with the
// dithered-binary fallback the thesis needed), and the region of interest from a box
// pass-through filter plus radius outlier removal on the depth cloud (PCL), projected
// into the colour image as a mask.
//
// `LearnPoses::kGroundTruth` renders the same views but takes the simulator's exact
// poses instead of the fiducial estimate, so the cost of the calibration step itself can
// be measured (compare the two modelbases' scores).
//
// Output views are a pure function of (model, options): the renderer and the sensor
// noise are seeded from options.seed and the view index.
//
//   LearnOptions o;                       // thesis defaults
//   LearnStats st;
//   std::vector<LearnedView> v = LearnViews(library, 1, o, &st);
//   // v[k].color, v[k].depth (registered to colour), v[k].mask, v[k].cam_from_obj

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "scenes/scene.h"

namespace testbed {

class ModelLibrary;

enum class LearnPoses { kFiducials, kGroundTruth };

struct LearnOptions {
  LearnPoses poses = LearnPoses::kFiducials;
  int views = 64;                 // thesis: 60-70 views per object
  double distance_m = 1.0;        // camera to board centre
  double elevation_deg = 35;      // camera above the board plane
  int color_width = 1280, color_height = 1024;  // Kinect v1 high-resolution colour
  int depth_width = 640, depth_height = 480;
  bool dithered_fallback = true;  // retry chessboard detection on a dithered binary image
  std::uint64_t seed = 1;
  int threads = 0;                // 0 = all cores; results do not depend on it
  // Added by the learning implementation (defaults reproduce the thesis set-up):
  double light_scale = 1.0;       // scales every light and the ambient term (< 1: dim room)
  double color_noise_sigma = -1;  // colour noise on [0,1]; < 0: the kinect_v1 preset's
  double depth_baseline_m = 0.025;  // colour camera to depth camera, along camera x
  double roi_margin_m = 0.01;     // pass-through box = object's box on the board + margin
  double roi_above_board_m = 0.008;  // box floor above the board plane (drops the board)
  double roi_radius_m = 0.02;     // radius outlier removal: >= roi_min_neighbors within it
  int roi_min_neighbors = 20;     // thesis: 20 neighbours within 2 cm
  int mask_close_px = 15;         // closing of the projected points (colour px), then hole fill
};

// One training view of one object, in the colour camera's frame.
struct LearnedView {
  int obj_id = 0;
  int view_index = 0;
  cv::Mat color;                  // CV_8UC3 BGR, color_width x color_height
  CameraIntrinsics intrinsics;    // of the colour image
  cv::Mat depth;                  // CV_32F metres registered to the colour image, 0 = none
  cv::Mat mask;                   // CV_8U 0/255 region of interest on the colour image
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();        // used pose
  Eigen::Isometry3d cam_from_obj_exact = Eigen::Isometry3d::Identity();  // simulator truth
  bool fallback_used = false;     // the dithered-binary retry found the boards
};

struct LearnStats {
  int views_rendered = 0;
  int views_posed = 0;            // views kept (boards found, or ground truth)
  int views_fallback = 0;         // of which the dithered fallback found the boards
  int views_failed = 0;           // dropped: no pose
  double median_translation_error_m = 0;  // fiducial pose vs exact (0 for ground truth)
  double median_rotation_error_deg = 0;
  double seconds = 0;
};

// Views of model `obj_id`. Throws std::invalid_argument on an unknown id or bad options.
std::vector<LearnedView> LearnViews(const ModelLibrary& library, int obj_id,
                                    const LearnOptions& options, LearnStats* stats = nullptr);

}  // namespace testbed
