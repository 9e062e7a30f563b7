#include "detectors/workspace/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace testbed::sharework {

namespace {
double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Why a segment is dropped (SegmentationOptions' rules), from its points' voxels.
struct SegmentExtent {
  bool border = false;   // a column in the grid's outer ring
  bool ceiling = false;  // a voxel in the top layer
  float min_z_m = std::numeric_limits<float>::infinity();
};

// Contour labels onto every frame's points; segments of >= min_segment_points that pass
// the rejection rules, centroids computed.
std::vector<Segment> BackProject(const std::vector<const ForegroundFrame*>& frames, const VoxelGrid& grid,
                                 const GroundProjection& gp, const ContourLabels& cl, const SegmentationOptions& o,
                                 SegmentationTimes* t) {
  std::vector<Segment> all(static_cast<std::size_t>(cl.num_outer));
  std::vector<SegmentExtent> extent(all.size());
  for (Segment& s : all) s.members.resize(frames.size());
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const std::vector<int> label = LabelPoints(grid, gp, cl, frames[f]->points);
    for (std::size_t i = 0; i < label.size(); ++i) {
      if (label[i] < 0) continue;
      const Eigen::Vector3f& p = frames[f]->points[i];
      Segment& s = all[static_cast<std::size_t>(label[i])];
      s.members[f].push_back(static_cast<int>(i));
      s.centroid_m += p.cast<double>();
      ++s.points;
      SegmentExtent& e = extent[static_cast<std::size_t>(label[i])];
      const Eigen::Vector3i c = grid.CellCoords(grid.CellOf(p));
      e.border = e.border || c.x() == 0 || c.y() == 0 || c.x() == grid.Nx() - 1 || c.y() == grid.Ny() - 1;
      e.ceiling = e.ceiling || c.z() == grid.Nz() - 1;
      e.min_z_m = std::min(e.min_z_m, p.z());
    }
  }
  std::vector<Segment> kept;
  for (std::size_t k = 0; k < all.size(); ++k) {
    Segment& s = all[k];
    const SegmentExtent& e = extent[k];
    if (s.points < o.min_segment_points) {
      ++t->dropped_small;
    } else if (o.reject_roi_border && e.border) {
      ++t->dropped_border;
    } else if (o.reject_roi_ceiling && e.ceiling) {
      ++t->dropped_ceiling;
    } else if (e.min_z_m > o.max_base_height_m) {
      ++t->dropped_floating;
    } else {
      s.centroid_m /= s.points;
      kept.push_back(std::move(s));
    }
  }
  return kept;
}

}  // namespace

ForegroundFrame ForegroundPoints(const cv::Mat& mask, const cv::Mat& depth, const CameraIntrinsics& k,
                                 const Eigen::Isometry3d& world_from_cam, const SegmentationOptions& o) {
  ForegroundFrame f;
  f.size = mask.size();
  const Eigen::Isometry3f w = world_from_cam.cast<float>();
  const Eigen::Vector3d lo(o.roi_center_m.x() - 0.5 * o.roi_size_m.x(), o.roi_center_m.y() - 0.5 * o.roi_size_m.y(),
                           o.z_min_m);
  const Eigen::Vector3d hi(o.roi_center_m.x() + 0.5 * o.roi_size_m.x(), o.roi_center_m.y() + 0.5 * o.roi_size_m.y(),
                           o.z_max_m);
  for (int v = 0; v < mask.rows; ++v) {
    const uchar* m = mask.ptr<uchar>(v);
    const float* d = depth.ptr<float>(v);
    for (int u = 0; u < mask.cols; ++u) {
      if (!m[u]) continue;
      ++f.mask_pixels;
      if (!(d[u] > 0)) continue;
      const Eigen::Vector3f p = w * k.Unproject(Eigen::Vector2d(u, v), d[u]);
      if (p.x() < lo.x() || p.y() < lo.y() || p.z() < lo.z() || p.x() >= hi.x() || p.y() >= hi.y() || p.z() >= hi.z())
        continue;
      f.points.push_back(p);
      f.pixels.push_back(v * mask.cols + u);
    }
  }
  return f;
}

cv::Rect ProjectedRoi(const SegmentationOptions& o, const CameraIntrinsics& k, const Eigen::Isometry3d& world_from_cam,
                      int margin_px) {
  const cv::Rect full(0, 0, k.width, k.height);
  const Eigen::Isometry3d cam_from_world = world_from_cam.inverse();
  double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d w(o.roi_center_m.x() + ((c & 1) ? 0.5 : -0.5) * o.roi_size_m.x(),
                            o.roi_center_m.y() + ((c & 2) ? 0.5 : -0.5) * o.roi_size_m.y(), (c & 4) ? o.z_max_m : o.z_min_m);
    const Eigen::Vector3d p = cam_from_world * w;
    if (p.z() <= 1e-3) return full;
    const Eigen::Vector2d px = k.Project(p);
    u0 = std::min(u0, px.x()), v0 = std::min(v0, px.y()), u1 = std::max(u1, px.x()), v1 = std::max(v1, px.y());
  }
  const cv::Rect r(static_cast<int>(std::floor(u0)) - margin_px, static_cast<int>(std::floor(v0)) - margin_px,
                   static_cast<int>(std::ceil(u1 - u0)) + 2 * margin_px + 1, static_cast<int>(std::ceil(v1 - v0)) + 2 * margin_px + 1);
  return r & full;
}

std::vector<Eigen::Vector3f> Segment::PointsOf(const std::vector<const ForegroundFrame*>& frames, std::size_t f) const {
  std::vector<Eigen::Vector3f> out;
  for (int i : members[f]) out.push_back(frames[f]->points[static_cast<std::size_t>(i)]);
  return out;
}

std::vector<Eigen::Vector3f> Segment::Points(const std::vector<const ForegroundFrame*>& frames) const {
  std::vector<Eigen::Vector3f> out;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const auto p = PointsOf(frames, f);
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

std::vector<Segment> SegmentFrames(const std::vector<const ForegroundFrame*>& frames, const SegmentationOptions& o,
                                   SegmentationTimes* times, SegmentationDebug* debug) {
  SegmentationTimes t;
  auto t0 = std::chrono::steady_clock::now();
  VoxelGrid grid(o);
  for (const ForegroundFrame* f : frames) grid.Add(f->points);
  t.voxel_s = Seconds(t0);
  t0 = std::chrono::steady_clock::now();
  const GroundProjection gp = ProjectToGround(grid, o);
  t.occupied_voxels = static_cast<int>(grid.OccupiedCells().size());
  t.projection_s = Seconds(t0);
  t0 = std::chrono::steady_clock::now();
  const ContourLabels cl = FindItemContours(gp, o);
  t.contours = cl.num_contours;
  t.outer_contours = cl.num_outer;
  t.contours_s = Seconds(t0);
  if (debug) *debug = {gp.image, cl.edges, cl.closed, cl.labels};
  t0 = std::chrono::steady_clock::now();
  std::vector<Segment> kept = BackProject(frames, grid, gp, cl, o, &t);
  t.backprojection_s = Seconds(t0);
  if (times) *times = t;
  return kept;
}

std::vector<std::vector<float>> DescribeSegment(const Segment& s, const std::vector<const ForegroundFrame*>& frames,
                                                MultiViewStrategy strategy, double leaf_m, std::uint64_t seed) {
  std::vector<std::vector<float>> out;
  if (strategy == MultiViewStrategy::kFusion) {
    for (std::size_t f = 0; f < frames.size(); ++f) {
      std::vector<float> d = EsfDescriptor(s.PointsOf(frames, f), seed + f);
      if (!d.empty()) out.push_back(std::move(d));
    }
    return out;
  }
  std::vector<Eigen::Vector3f> pts = s.Points(frames);
  if (strategy == MultiViewStrategy::kConcatVoxel) pts = VoxelFilter(pts, leaf_m);
  std::vector<float> d = EsfDescriptor(pts, seed);
  if (!d.empty()) out.push_back(std::move(d));
  return out;
}

}  // namespace testbed::sharework
