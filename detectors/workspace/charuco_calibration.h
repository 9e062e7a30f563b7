#pragma once
// Paper 004, section 3.3: network calibration of the cameras to one global frame with
// ChArUco boards (OpenCV aruco, 4.6 API). The simulator side renders a board lying at a
// known place into a camera's view (a plane seen through a pinhole is a homography of the
// board image; surfaces nearer than the board hide it); the pipeline side detects the
// markers, interpolates the chessboard corners, estimates cam_from_board and chains the
// poses: a camera that sees a board of known pose is calibrated, a board seen by a
// calibrated camera gets its pose, and so on from the anchor board that defines the
// world (the pairwise chaining the paper used when one board is not seen by all).
//
//   const CharucoBoardSpec board = CharucoBoardSpec::Large();        // 2.23 x 1.5 m
//   cv::Mat view = RenderBoard(board, world_from_board, empty_image); // the camera's image
//   BoardObservation o = DetectBoard(board, view, empty_image.intrinsics);
//   NetworkCalibration n = ChainCalibration(observations, layout);    // [camera][board]
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "detectors/workspace/detector_impl.h"
#include "sim/frame.h"

namespace testbed::sharework {

struct CharucoBoardSpec {
  int squares_x = 9, squares_y = 6;
  double square_m = 0.245, marker_m = 0.18;
  int dictionary = 0;  // cv::aruco::PREDEFINED_DICTIONARY_NAME (0 = DICT_4X4_50)
  double SizeX() const { return squares_x * square_m; }
  double SizeY() const { return squares_y * square_m; }
  static CharucoBoardSpec Large();  // 2.23 x 1.5 m print: 9 x 6 squares of 0.245 m
  static CharucoBoardSpec A0();     // DIN A0 (1.189 x 0.841 m): 7 x 5 squares of 0.165 m
};

// The board's image (CV_8U) at `px_per_m`. The board frame is that of OpenCV 4.6's board
// object points: origin at the drawn image's top-left corner, x right, y down, z into
// the board (the print faces -z).
cv::Mat BoardImage(const CharucoBoardSpec& board, double px_per_m);

// The camera's colour image with the board lying at world_from_board drawn in (grey
// levels), where the board is the first surface (`view.depth`: the empty scene).
cv::Mat RenderBoard(const CharucoBoardSpec& board, const Eigen::Isometry3d& world_from_board, const SensorImage& view,
                    double px_per_m = 1000);

struct BoardObservation {
  bool found = false;
  int markers = 0, corners = 0;
  double reprojection_px = 0;  // RMS over the interpolated corners
  Eigen::Isometry3d cam_from_board = Eigen::Isometry3d::Identity();
};
// Needs >= 6 interpolated corners for a pose.
BoardObservation DetectBoard(const CharucoBoardSpec& board, const cv::Mat& bgr, const CameraIntrinsics& intrinsics);

struct NetworkCalibration {
  std::vector<std::optional<Eigen::Isometry3d>> world_from_cam;   // per camera
  std::vector<std::optional<Eigen::Isometry3d>> world_from_board;  // per board
  std::vector<double> reprojection_px;                             // per camera (0 if none)
  std::vector<int> hops;  // per camera: boards between it and the anchor (1 = sees it)
};
// observations[c][b]; board 0 is the anchor at world_from_board0. Among several known
// boards a camera takes the one seen with the most corners.
NetworkCalibration ChainCalibration(const std::vector<std::vector<BoardObservation>>& observations,
                                    const Eigen::Isometry3d& world_from_board0);

// Board positions in the hall: "large": one board on the table centre (the anchor);
// "a0": an A0 board on the table centre plus four on the floor beside the table.
std::vector<Eigen::Isometry3d> BoardLayout(const std::string& board_name, double table_height_m = 0.75);
CharucoBoardSpec BoardOf(const std::string& board_name);

}  // namespace testbed::sharework

namespace testbed {
// LearnBackground with extrinsics = "charuco": renders the layout's boards into each
// camera's first empty frame, calibrates, sets used_world_from_cam (cameras that could
// not be calibrated keep the given extrinsics and count as failures) and the statistics.
void CalibrateSceneCameras(ShareworkDetector::Impl& impl, const Capture& empty_frame,
                           ShareworkDetector::Impl::SceneState* scene);
}  // namespace testbed
