#pragma once
// Private to detectors/tod/learning.cc (tests may use it): camera pose from the board's
// two chessboards (paper 003, 3.1 "Camera Calibration"). Each pattern is searched with
// cv::findChessboardCorners and refined with cv::cornerSubPix; the corner order is
// checked against the image (the pattern's squares must have the colours the board
// says), then one solvePnP over every corner found gives cam_from_board. As in the
// thesis, when no pattern is found on the grey image, detection is retried on a
// dithered binary version of it (Floyd-Steinberg, as ImageMagick's -monochrome).
//
//   FiducialResult r = EstimateBoardPose(color, intrinsics, DefaultBoard(), {});
//   if (r.found) cam_from_obj = r.cam_from_board * board_from_obj;
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>
#include <vector>

#include "detectors/tod/learning_board.h"
#include "scenes/scene.h"

namespace testbed::tod_learning {

struct FiducialOptions {
  bool dithered_fallback = true;
  bool try_plain = true;  // false: go straight to the dithered image (tests)
};

struct FiducialResult {
  bool found = false;
  bool fallback_used = false;  // found only on the dithered binary image
  bool pattern_found[2] = {false, false};
  Eigen::Isometry3d cam_from_board = Eigen::Isometry3d::Identity();
  std::vector<cv::Point2f> corners;  // every corner used, in the image
  double rms_px = 0;                 // reprojection RMS of the final pose
};

// bgr: CV_8UC3 (or CV_8U grey) image of camera `k`.
FiducialResult EstimateBoardPose(const cv::Mat& bgr, const CameraIntrinsics& k,
                                 const BoardGeometry& board, const FiducialOptions& options);

// Floyd-Steinberg (serpentine) dithering of a grey image to 0 / 255, after stretching
// its 1st..99th percentile to the full range.
cv::Mat DitheredBinary(const cv::Mat& grey);

}  // namespace testbed::tod_learning
