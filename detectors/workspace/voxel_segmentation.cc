#include "detectors/workspace/voxel_segmentation.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace testbed::sharework {

namespace {
bool Fail(std::string* error, const std::string& what) {
  if (error) *error = what;
  return false;
}
std::string Num(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}
}  // namespace

bool SegmentationOptions::IsValid(std::string* error) const {
  if (!(voxel_size_m > 0)) return Fail(error, "voxel_size_m: must be > 0 (got " + Num(voxel_size_m) + ")");
  if (!(roi_size_m.x() > 0 && roi_size_m.y() > 0)) return Fail(error, "roi_size_m: must be > 0");
  if (!(z_max_m > z_min_m)) return Fail(error, "z_max_m: must be > z_min_m (got " + Num(z_max_m) + ")");
  const int s = static_cast<int>(std::lround(std::sqrt(double(subpixels))));
  if (subpixels < 1 || s * s != subpixels) {
    return Fail(error, "subpixels: must be a square number >= 1 (got " + Num(subpixels) + ")");
  }
  if (closing_kernel_px < 1) return Fail(error, "closing_kernel_px: must be >= 1 (got " + Num(closing_kernel_px) + ")");
  if (min_segment_points < 1) return Fail(error, "min_segment_points: must be >= 1");
  if (min_voxel_points < 1) return Fail(error, "min_voxel_points: must be >= 1");
  const double cells = std::ceil(roi_size_m.x() / voxel_size_m) * std::ceil(roi_size_m.y() / voxel_size_m) *
                       std::ceil((z_max_m - z_min_m) / voxel_size_m);
  if (cells > 2e8) return Fail(error, "voxel_size_m: grid of " + Num(cells) + " cells is too large");
  return true;
}

VoxelGrid::VoxelGrid(const SegmentationOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument("sharework segmentation: " + error);
  v_ = o.voxel_size_m;
  min_ = Eigen::Vector3d(o.roi_center_m.x() - 0.5 * o.roi_size_m.x(), o.roi_center_m.y() - 0.5 * o.roi_size_m.y(),
                         o.z_min_m);
  nx_ = static_cast<int>(std::ceil(o.roi_size_m.x() / v_ - 1e-9));
  ny_ = static_cast<int>(std::ceil(o.roi_size_m.y() / v_ - 1e-9));
  nz_ = static_cast<int>(std::ceil((o.z_max_m - o.z_min_m) / v_ - 1e-9));
  min_points_ = o.min_voxel_points;
  counts_.assign(static_cast<std::size_t>(nx_) * ny_ * nz_, 0);
}

int VoxelGrid::CellOf(const Eigen::Vector3f& p) const {
  const double fx = (p.x() - min_.x()) / v_, fy = (p.y() - min_.y()) / v_, fz = (p.z() - min_.z()) / v_;
  if (!(fx >= 0 && fy >= 0 && fz >= 0)) return -1;  // also NaN
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy), iz = static_cast<int>(fz);
  if (ix >= nx_ || iy >= ny_ || iz >= nz_) return -1;
  return (iz * ny_ + iy) * nx_ + ix;
}

Eigen::Vector3i VoxelGrid::CellCoords(int cell) const {
  return Eigen::Vector3i(cell % nx_, (cell / nx_) % ny_, cell / (nx_ * ny_));
}

int VoxelGrid::Add(const std::vector<Eigen::Vector3f>& points) {
  int inside = 0;
  for (const Eigen::Vector3f& p : points) {
    const int c = CellOf(p);
    if (c < 0) continue;
    ++counts_[static_cast<std::size_t>(c)];
    ++inside;
  }
  return inside;
}

std::vector<int> VoxelGrid::OccupiedCells() const {
  std::vector<int> cells;
  for (std::size_t c = 0; c < counts_.size(); ++c)
    if (counts_[c] >= static_cast<std::uint32_t>(min_points_)) cells.push_back(static_cast<int>(c));
  return cells;
}

GroundProjection ProjectToGround(const VoxelGrid& grid, const SegmentationOptions& o) {
  GroundProjection gp;
  gp.s = static_cast<int>(std::lround(std::sqrt(double(o.subpixels))));
  gp.pad = gp.s;
  gp.image = cv::Mat::zeros(grid.Ny() * gp.s + 2 * gp.pad, grid.Nx() * gp.s + 2 * gp.pad, CV_8U);
  for (int cell : grid.OccupiedCells()) {
    const Eigen::Vector3i c = grid.CellCoords(cell);
    gp.image(cv::Rect(gp.pad + c.x() * gp.s, gp.pad + c.y() * gp.s, gp.s, gp.s)).setTo(255);
  }
  return gp;
}

// The region of a kept top-level contour is the 8-connected region of (ground image |
// closed edges) its points lie on, not the contour polygon filled: where two occupied
// columns touch only at a corner, Canny's non-maximum suppression leaves a one-pixel gap
// in the edge ring that the 2 x 2 closing does not bridge, findContours then traces an
// open curve (area ~0, no hole child) and a filled polygon would lose the whole item
// (three or four items in one merged blob vanished: 82 of 83 FN on tuning seeds 1-6).
ContourLabels FindItemContours(const GroundProjection& gp, const SegmentationOptions& o) {
  ContourLabels out;
  cv::Canny(gp.image, out.edges, o.canny_low, o.canny_high);
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(o.closing_kernel_px, o.closing_kernel_px));
  cv::morphologyEx(out.edges, out.closed, cv::MORPH_CLOSE, kernel);
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(out.closed, contours, hierarchy, cv::RETR_TREE, cv::CHAIN_APPROX_SIMPLE);
  out.num_contours = static_cast<int>(contours.size());
  cv::Mat regions;
  const int num_regions = cv::connectedComponents(gp.image | out.closed, regions, 8, CV_32S);
  std::vector<double> region_area(static_cast<std::size_t>(num_regions), 0);
  for (int y = 0; y < regions.rows; ++y)
    for (int x = 0; x < regions.cols; ++x) region_area[static_cast<std::size_t>(regions.at<int>(y, x))] += 1;
  std::vector<int> label_of_region(static_cast<std::size_t>(num_regions), -1);
  for (std::size_t k = 0; k < contours.size(); ++k) {
    if (hierarchy[k][3] >= 0) continue;  // inner contours: the paper keeps outer ones only
    const int r = regions.at<int>(contours[k][0]);
    if (r <= 0 || label_of_region[static_cast<std::size_t>(r)] >= 0) continue;  // region already kept
    const double area = region_area[static_cast<std::size_t>(r)];
    if (area < o.min_contour_area_px) continue;
    label_of_region[static_cast<std::size_t>(r)] = out.num_outer++;
    out.area_px.push_back(area);
  }
  out.labels = cv::Mat(gp.image.size(), CV_32S, cv::Scalar(-1));
  for (int y = 0; y < regions.rows; ++y)
    for (int x = 0; x < regions.cols; ++x) {
      const int r = regions.at<int>(y, x);
      if (r > 0) out.labels.at<int>(y, x) = label_of_region[static_cast<std::size_t>(r)];
    }
  return out;
}

std::vector<int> LabelPoints(const VoxelGrid& grid, const GroundProjection& gp, const ContourLabels& cl,
                             const std::vector<Eigen::Vector3f>& points) {
  std::vector<int> label(points.size(), -1);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const int cell = grid.CellOf(points[i]);
    if (cell < 0) continue;
    const Eigen::Vector3i c = grid.CellCoords(cell);
    const int u = gp.pad + c.x() * gp.s + gp.s / 2, v = gp.pad + c.y() * gp.s + gp.s / 2;
    label[i] = cl.labels.at<int>(v, u);
  }
  return label;
}

}  // namespace testbed::sharework
