#pragma once
// Private to detectors/tod/learning.cc: the calibration board of TOD's learning set-up
// (paper 003, figure 3.3) and the scene of one learning view.
//
// The board is a flat 40 x 30 cm rectangle (board frame: origin at its centre, x along
// the 40 cm side, y along the 30 cm side, z up, top surface at z = 0) printed white with
// two chessboards on opposite sides of the object, one at x < 0 and one at x > 0. The
// two patterns have different sizes (4 x 9 and 5 x 8 squares), so each is found on its
// own, and both have one odd and one even side, so a pattern seen rotated by 180 degrees
// has every square's colour swapped: the corner order can be checked against the image.
//
//   BoardGeometry g = DefaultBoard();
//   Model board = MakeBoardModel(g, board_id);
//   std::vector<cv::Point3f> p = g.patterns[0].CornersInBoard();   // row-major corners
#include <Eigen/Geometry>
#include <opencv2/core/types.hpp>
#include <vector>

#include "models/model_library.h"

namespace testbed::tod_learning {

struct ChessPattern {
  int squares_x = 4, squares_y = 9;   // squares along board x and y
  double square_m = 0.018;
  Eigen::Vector2d origin{0, 0};       // board-frame (x, y) of the outer corner of square (0, 0)
  // Square (i, j) (i along x, j along y) is black when (i + j) is even.
  int InnerX() const { return squares_x - 1; }
  int InnerY() const { return squares_y - 1; }
  cv::Size PatternSize() const { return {InnerX(), InnerY()}; }  // OpenCV (per row, rows)
  // Inner corner (a, b), a in [0, InnerX), b in [0, InnerY), in the board frame (z = 0).
  Eigen::Vector3d Corner(int a, int b) const;
  // All inner corners, row-major: b outer, a inner (index b * InnerX() + a).
  std::vector<cv::Point3f> CornersInBoard() const;
  // Centre of square (i, j) in the board frame.
  Eigen::Vector3d SquareCentre(int i, int j) const;
};

struct BoardGeometry {
  double size_x = 0.40, size_y = 0.30;  // metres
  double px_per_m = 2000;               // texture resolution
  ChessPattern patterns[2];
};

BoardGeometry DefaultBoard();

// The board as a model (one textured quad at z = 0, normal +z) with id `id`.
Model MakeBoardModel(const BoardGeometry& g, int id, const std::string& name);

// board_from_obj: the model stands upright at the board centre, between the two
// patterns, its longer horizontal side along the board's y axis.
Eigen::Isometry3d PlaceObjectOnBoard(const Model& model);

}  // namespace testbed::tod_learning
