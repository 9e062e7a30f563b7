#include "detectors/vfh/vfh_detector.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <mutex>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <pcl/features/vfh.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "detectors/edgelets/depth_regions.h"
#include "sim/depth_cloud.h"

namespace testbed {

const std::vector<ParamSpec>& VfhParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::Int("views", 40, "training views per object on the viewing hemisphere", 1, 5000),
      ParamSpec::Number("view_radius_m", 1.0, "training camera distance, metres", 0.1, 10),
      ParamSpec::Int("stride_px", 2, "every stride-th pixel of a segment goes into its cloud", 1, 16),
      ParamSpec::Int("min_points", 50, "clusters with fewer points are skipped", 3, 1e9),
      ParamSpec::Number("bg_threshold_m", 0.015, "foreground: nearer than the background by this (plus 1 % of depth), metres", 0, 10),
      ParamSpec::Int("min_region_px", 150, "smaller foreground components are ignored, pixels", 0, 1e9),
      ParamSpec::Number("min_score", 0, "clusters whose best histogram intersection is below this give no detection", 0, 1),
  };
  return specs;
}

namespace {

using Histogram = std::array<float, 308>;

struct TrainedView {
  int obj_id = 0;
  Histogram hist{};
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  Eigen::Vector3d centroid_cam = Eigen::Vector3d::Zero();  // of the view's cloud
};

// VFH of the points of `cloud` selected by `keep(u, v)` (every stride-th pixel); false
// with fewer than min_points valid points with normals.
template <typename Keep>
bool CloudVfh(const OrganizedCloud& cloud, int stride, int min_points, Keep&& keep, Histogram* hist,
              Eigen::Vector3d* centroid) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr pts(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int v = 0; v < cloud.height; v += stride) {
    for (int u = 0; u < cloud.width; u += stride) {
      if (!keep(u, v) || !cloud.Valid(u, v) || std::isnan(cloud.Normal(u, v).x())) continue;
      const Eigen::Vector3f& p = cloud.Point(u, v);
      const Eigen::Vector3f& n = cloud.Normal(u, v);
      pts->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      normals->push_back(pcl::Normal(n.x(), n.y(), n.z()));
      sum += p.cast<double>();
    }
  }
  if (static_cast<int>(pts->size()) < min_points) return false;
  pcl::VFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> vfh;
  vfh.setInputCloud(pts);
  vfh.setInputNormals(normals);
  vfh.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  pcl::PointCloud<pcl::VFHSignature308> out;
  vfh.compute(out);
  if (out.empty()) return false;
  double total = 0;
  for (int i = 0; i < 308; ++i) total += out[0].histogram[i];
  for (int i = 0; i < 308; ++i) (*hist)[i] = total > 0 ? static_cast<float>(out[0].histogram[i] / total) : 0.f;
  *centroid = sum / static_cast<double>(pts->size());
  return true;
}

double Intersection(const Histogram& a, const Histogram& b) {
  double s = 0;
  for (int i = 0; i < 308; ++i) s += std::min(a[i], b[i]);
  return s;
}

}  // namespace

struct VfhDetector::Impl {
  int views = 40, stride = 2, min_points = 50;
  double radius = 1.0, min_score = 0;
  edgelets::RegionOptions regions;
  std::vector<TrainedView> trained;
  mutable std::mutex mutex;
  std::map<int, cv::Mat> backgrounds;
  mutable long long images = 0, clusters = 0, matched = 0;
  mutable double time_total_s = 0;
  double train_s = 0;
};

VfhDetector::VfhDetector(DetectorParams params) : params_(std::move(params)), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.views = static_cast<int>(params_.Int("views"));
  m.radius = params_.Number("view_radius_m");
  m.stride = static_cast<int>(params_.Int("stride_px"));
  m.min_points = static_cast<int>(params_.Int("min_points"));
  m.regions.min_diff_m = params_.Number("bg_threshold_m");
  m.regions.min_area_px = static_cast<int>(params_.Int("min_region_px"));
  m.regions.margin_px = 0;
  m.min_score = params_.Number("min_score");
}

VfhDetector::~VfhDetector() = default;

std::string VfhDetector::Description() const {
  return "paper 000's comparison: PCL VFH (308 bins) per training view and per depth-foreground cluster, histogram "
         "intersection";
}

void VfhDetector::Train(const ModelLibrary& library, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  impl_->trained.clear();
  for (int id : library.Ids()) {
    for (const TrainingView& v : renderer.ViewSphere(id, impl_->views, impl_->radius, true)) {
      const OrganizedCloud cloud = DepthToCloud(v.image);
      TrainedView t;
      t.obj_id = id;
      t.cam_from_obj = v.cam_from_obj;
      auto in_mask = [&](int u, int w) { return v.mask.at<unsigned char>(w, u) != 0; };
      if (CloudVfh(cloud, impl_->stride, impl_->min_points, in_mask, &t.hist, &t.centroid_cam))
        impl_->trained.push_back(t);
    }
  }
  impl_->train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void VfhDetector::LearnBackground(int scene_id, const std::vector<Capture>& empty_frames) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->backgrounds[scene_id] = edgelets::BackgroundDepth(empty_frames);
}

Detections VfhDetector::Detect(const Capture& capture) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Impl& m = *impl_;
  Detections out;
  const SensorImage& image = capture.Image(0);
  if (image.depth.empty()) return out;
  cv::Mat bg;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    auto it = m.backgrounds.find(capture.SceneId());
    if (it != m.backgrounds.end()) bg = it->second;
  }
  const edgelets::ForegroundRegions r = edgelets::FindForegroundRegions(image.depth, bg, m.regions);
  const OrganizedCloud cloud = DepthToCloud(image);
  int matched = 0;
  for (std::size_t k = 0; k < r.boxes.size(); ++k) {
    const int label = static_cast<int>(k) + 1;
    Histogram h{};
    Eigen::Vector3d centroid;
    auto in_cluster = [&](int u, int v) { return r.labels.at<int>(v, u) == label; };
    if (!CloudVfh(cloud, m.stride, m.min_points, in_cluster, &h, &centroid)) continue;
    int best = -1;
    double best_s = -1;
    for (std::size_t i = 0; i < m.trained.size(); ++i) {
      const double s = Intersection(h, m.trained[i].hist);
      if (s > best_s) best_s = s, best = static_cast<int>(i);
    }
    if (best < 0 || best_s < m.min_score) continue;
    const TrainedView& t = m.trained[best];
    Detection d;
    d.obj_id = t.obj_id;
    d.score = best_s;
    const Eigen::Matrix3d align = Eigen::Quaterniond::FromTwoVectors(t.centroid_cam, centroid).toRotationMatrix();
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() = align * t.cam_from_obj.linear();
    const Eigen::Vector3d centroid_obj = t.cam_from_obj.inverse() * t.centroid_cam;
    pose.translation() = centroid - pose.linear() * centroid_obj;
    d.cam_from_obj = pose;
    const cv::Rect& b = r.boxes[k];
    d.box = std::array<double, 4>{double(b.x), double(b.y), double(b.width), double(b.height)};
    d.world_position = image.world_from_cam * centroid;
    d.sensor = image.camera;
    d.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.detections.push_back(d);
    ++matched;
  }
  std::lock_guard<std::mutex> lock(m.mutex);
  ++m.images;
  m.clusters += static_cast<long long>(r.boxes.size());
  m.matched += matched;
  m.time_total_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

std::string VfhDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  const double n = std::max<long long>(1, m.images);
  return nlohmann::json{{"training", {{"views", m.trained.size()}, {"time_total_s", m.train_s}}},
                        {"detection",
                         {{"images", m.images}, {"mean_clusters", m.clusters / n}, {"mean_detections", m.matched / n},
                          {"mean_time_total_s", m.time_total_s / n}}}}
      .dump();
}

}  // namespace testbed
