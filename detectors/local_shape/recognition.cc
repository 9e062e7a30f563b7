// PCL-heavy translation unit: k-d tree over the scene seeds and the ICP refinement.
#include "detectors/local_shape/recognition.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Geometry>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include "core/random.h"

namespace testbed {
namespace local_shape {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

pcl::PointCloud<pcl::PointXYZ>::Ptr ToCloud(const std::vector<Eigen::Vector3f>& pts) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
  c->resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) (*c)[i].getVector3fMap() = pts[i];
  return c;
}

// Index into the cumulative weights `cdf` (last element = total) for u in [0, 1).
int SampleIndex(const std::vector<double>& cdf, double u) {
  const double x = u * cdf.back();
  return static_cast<int>(std::upper_bound(cdf.begin(), cdf.end(), x) - cdf.begin());
}

int CountInliers(const Eigen::Isometry3f& s_from_m, const std::vector<Eigen::Vector3f>& model,
                 const std::vector<Eigen::Vector3f>& scene, const std::vector<Match>& all, float thr2) {
  int n = 0;
  for (const Match& m : all)
    if ((s_from_m * model[static_cast<size_t>(m.query)] - scene[static_cast<size_t>(m.target)]).squaredNorm() <= thr2) ++n;
  return n;
}

struct Hypothesis {
  Eigen::Isometry3f scene_from_model = Eigen::Isometry3f::Identity();
  int inliers = 0;
  int iterations = 0;
};

Hypothesis WeightedRansac(const std::vector<Eigen::Vector3f>& model, const std::vector<Eigen::Vector3f>& scene,
                          const std::vector<Match>& top, const std::vector<Match>& all,
                          const RecognitionOptions& o, std::uint64_t seed) {
  Hypothesis best;
  if (top.size() < 3) return best;
  std::vector<double> cdf(top.size());
  double acc = 0;
  for (size_t i = 0; i < top.size(); ++i) cdf[i] = acc += std::max(1e-3, 1.0 - static_cast<double>(top[i].ratio));
  RandomStream rng(seed);
  const float thr2 = static_cast<float>(o.inlier_threshold_m * o.inlier_threshold_m);
  for (int it = 0; it < o.ransac_iterations; ++it) {
    ++best.iterations;
    int idx[3];
    idx[0] = SampleIndex(cdf, rng.Uniform());
    idx[1] = SampleIndex(cdf, rng.Uniform());
    idx[2] = SampleIndex(cdf, rng.Uniform());
    if (idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2]) continue;
    Eigen::Matrix3f src, dst;
    for (int k = 0; k < 3; ++k) {
      src.col(k) = model[static_cast<size_t>(top[static_cast<size_t>(idx[k])].query)];
      dst.col(k) = scene[static_cast<size_t>(top[static_cast<size_t>(idx[k])].target)];
    }
    // Degenerate (nearly collinear or coincident) samples give no pose.
    if ((src.col(1) - src.col(0)).cross(src.col(2) - src.col(0)).norm() < 1e-6f) continue;
    Eigen::Isometry3f h;
    h.matrix() = Eigen::umeyama(src, dst, false);
    const int n = CountInliers(h, model, scene, all, thr2);
    if (n > best.inliers) best.inliers = n, best.scene_from_model = h;
  }
  return best;
}

}  // namespace

struct SceneSeeds::Impl {
  pcl::KdTreeFLANN<pcl::PointXYZ> tree{false};
};

SceneSeeds::SceneSeeds(std::vector<Eigen::Vector3f> points)
    : points_(std::move(points)), removed_(points_.size(), 0), impl_(new Impl) {
  if (!points_.empty()) impl_->tree.setInputCloud(ToCloud(points_));
}

SceneSeeds::~SceneSeeds() = default;

std::vector<int> SceneSeeds::Within(const Eigen::Vector3f& centre, double radius_m) const {
  std::vector<int> out;
  if (points_.empty()) return out;
  pcl::PointXYZ q;
  q.getVector3fMap() = centre;
  pcl::Indices idx;
  std::vector<float> d2;
  impl_->tree.radiusSearch(q, radius_m, idx, d2);
  for (int i : idx)
    if (!removed_[static_cast<size_t>(i)]) out.push_back(i);
  std::sort(out.begin(), out.end());
  return out;
}

int SceneSeeds::RemoveNear(const std::vector<Eigen::Vector3f>& points, double radius_m) {
  int n = 0;
  for (const Eigen::Vector3f& p : points)
    for (int i : Within(p, radius_m)) removed_[static_cast<size_t>(i)] = 1, ++n;
  return n;
}

PoseResult RecognizeObject(const std::vector<Eigen::Vector3f>& model_points, const SceneSeeds& scene,
                           const std::vector<Match>& matches_in, const RecognitionOptions& o,
                           std::uint64_t seed) {
  PoseResult r;
  std::vector<Match> all;
  for (const Match& m : matches_in)
    if (!scene.Removed(m.target)) all.push_back(m);
  std::stable_sort(all.begin(), all.end(), [](const Match& a, const Match& b) { return a.ratio < b.ratio; });
  const size_t top_n = std::max<size_t>(3, static_cast<size_t>(std::ceil(o.top_fraction * static_cast<double>(all.size()))));
  const std::vector<Match> top(all.begin(), all.begin() + static_cast<long>(std::min(top_n, all.size())));
  r.correspondences = static_cast<int>(top.size());
  auto t0 = std::chrono::steady_clock::now();
  const Hypothesis h = WeightedRansac(model_points, scene.Points(), top, all, o, seed);
  r.time_ransac_s = Seconds(t0);
  r.iterations = h.iterations;
  r.inliers = h.inliers;
  const int floor = std::max(3, static_cast<int>(std::ceil(o.min_inlier_fraction * static_cast<double>(model_points.size()))));
  if (h.inliers < floor) return r;
  // ICP on the model seeds against the scene seeds around the hypothesis.
  t0 = std::chrono::steady_clock::now();
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  float radius = 0;
  for (const Eigen::Vector3f& p : model_points) centre += p;
  centre /= static_cast<float>(model_points.size());
  for (const Eigen::Vector3f& p : model_points) radius = std::max(radius, (p - centre).norm());
  std::vector<Eigen::Vector3f> near;
  for (int i : scene.Within(h.scene_from_model * centre, 1.2 * radius + o.icp_max_distance_m))
    near.push_back(scene.Points()[static_cast<size_t>(i)]);
  Eigen::Isometry3f pose = h.scene_from_model;
  if (near.size() >= 3 && o.icp_iterations > 0) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(ToCloud(model_points));
    icp.setInputTarget(ToCloud(near));
    icp.setMaximumIterations(o.icp_iterations);
    icp.setMaxCorrespondenceDistance(o.icp_max_distance_m);
    icp.setTransformationEpsilon(1e-12);
    icp.setEuclideanFitnessEpsilon(1e-14);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    icp.align(aligned, pose.matrix());
    if (icp.hasConverged()) {
      pose.matrix() = icp.getFinalTransformation();
      r.icp_fitness_m2 = icp.getFitnessScore(o.icp_max_distance_m);
    }
  }
  r.time_icp_s = Seconds(t0);
  r.inliers = std::max(r.inliers, CountInliers(pose, model_points, scene.Points(), all,
                                               static_cast<float>(o.inlier_threshold_m * o.inlier_threshold_m)));
  r.scene_from_model = pose.cast<double>();
  r.accepted = true;
  return r;
}

}  // namespace local_shape
}  // namespace testbed
