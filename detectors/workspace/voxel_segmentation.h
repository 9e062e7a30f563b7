#pragma once
// Paper 004, section 4.3: merging the cameras' foreground clouds into one fixed voxel grid
// in world coordinates, projecting the grid onto the ground plane over the region of
// interest (ROI) with sub-pixels, finding the items' outer contours (Canny, elliptic
// closing, Suzuki-Abe contours with their hierarchy) and projecting the contours back
// onto the merged cloud to get one 3D segment per item.
//
//   SegmentationOptions o;                 // the paper's defaults: 10 cm voxels, 16 sub-pixels
//   VoxelGrid grid(o);
//   grid.Add(points_in_world);             // every camera's foreground points
//   GroundProjection gp = ProjectToGround(grid, o);
//   ContourLabels cl = FindItemContours(gp, o);
//   std::vector<int> label = LabelPoints(grid, cl, points_in_world);  // -1 = no segment
//
// World: metres, z up, the table top at z = 0 (DESIGN.md). The grid is fixed: its cells
// are [min + i v, min + (i + 1) v) from the ROI's minimum corner, so it can be laid out
// before the first point arrives (the paper initialises it offline).
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace testbed::sharework {

struct SegmentationOptions {
  double voxel_size_m = 0.10;            // side of a voxel (the cameras' mean depth error)
  Eigen::Vector2d roi_center_m{0, 0};    // ROI centre in the world xy plane
  Eigen::Vector2d roi_size_m{2.5, 2.0};  // the paper's 2.5 x 2 m around the table
  double z_min_m = 0.01;                 // projection height range above the table top
  double z_max_m = 1.0;
  int subpixels = 16;                    // sub-pixels per projected voxel (a square number)
  double canny_low = 40, canny_high = 80;
  int closing_kernel_px = 2;             // elliptic structuring element, size in sub-pixels
  double min_contour_area_px = 8;        // region area in sub-pixels (a one-voxel blob: ~30 with its ring)
  int min_segment_points = 50;
  int min_voxel_points = 1;              // points for a voxel to count as occupied
  // Items rest on the table inside the ROI (not in the paper, which leaves such segments
  // to the classifier: "temporarily static objects ... will be sorted out by the
  // classification"; our forest has no "other" class). A segment is dropped when it
  //   reject_roi_border:  has a column in the grid's outer ring (it crosses the ROI's side
  //                       walls: an object that extends beyond the workspace, e.g. the
  //                       walking person's arm and torso reaching in),
  //   reject_roi_ceiling: has a voxel in the top layer (taller than the projection height:
  //                       a standing person),
  //   max_base_height_m:  has its lowest point higher than this above the table top (it
  //                       does not rest on the table: a hand or arm over it).
  bool reject_roi_border = true;
  bool reject_roi_ceiling = true;
  double max_base_height_m = 0.10;
  // Names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

// Fixed grid over the ROI box [roi - size/2, roi + size/2] x [z_min, z_max].
class VoxelGrid {
 public:
  explicit VoxelGrid(const SegmentationOptions& options);
  // Counts every point inside the box; returns how many were inside.
  int Add(const std::vector<Eigen::Vector3f>& points_in_world);
  // Linear cell index of a point, or -1 outside the box.
  int CellOf(const Eigen::Vector3f& p) const;
  Eigen::Vector3i CellCoords(int cell) const;
  bool Occupied(int cell) const { return counts_[static_cast<std::size_t>(cell)] >= static_cast<std::uint32_t>(min_points_); }
  // Occupied cells, ascending, each once.
  std::vector<int> OccupiedCells() const;
  int Nx() const { return nx_; }
  int Ny() const { return ny_; }
  int Nz() const { return nz_; }
  Eigen::Vector3d Min() const { return min_; }
  double VoxelSize() const { return v_; }

 private:
  Eigen::Vector3d min_;
  double v_ = 0.1;
  int nx_ = 0, ny_ = 0, nz_ = 0, min_points_ = 1;
  std::vector<std::uint32_t> counts_;
};

// The ground-parallel image: column (ix, iy) of the grid becomes a block of s x s
// sub-pixels (s = sqrt(subpixels)) at (pad + ix s, pad + iy s), 255 when any voxel of the
// column is occupied; `pad` = s empty sub-pixels around the ROI so border items close.
struct GroundProjection {
  cv::Mat image;  // CV_8U 0 / 255
  int s = 4, pad = 4;
};
GroundProjection ProjectToGround(const VoxelGrid& grid, const SegmentationOptions& options);

// The items' outer contours: Canny, closing, findContours(RETR_TREE); top-level contours
// (no parent in the hierarchy); each one's region is the 8-connected region of (image |
// closed edges) it lies on (the occupied columns it outlines and its edge ring), kept when
// its area is >= min_contour_area_px, one label per region in `labels` (CV_32S, -1 = none).
struct ContourLabels {
  cv::Mat edges, closed;  // the intermediate images (Fig. 8)
  cv::Mat labels;
  int num_contours = 0;         // every contour Suzuki-Abe found (all levels)
  int num_outer = 0;            // top-level ones kept
  std::vector<double> area_px;  // per kept contour: its region's area in sub-pixels
};
ContourLabels FindItemContours(const GroundProjection& projection, const SegmentationOptions& options);

// Per point: the kept contour its voxel column falls in, or -1 (outside the ROI box or no
// contour).
std::vector<int> LabelPoints(const VoxelGrid& grid, const GroundProjection& projection,
                             const ContourLabels& contours, const std::vector<Eigen::Vector3f>& points_in_world);

}  // namespace testbed::sharework
