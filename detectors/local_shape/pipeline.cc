#include "detectors/local_shape/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>

#include "sim/depth_cloud.h"

namespace testbed {
namespace local_shape {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<Eigen::Vector3f> Gather(const std::vector<Eigen::Vector3f>& pts, const std::vector<int>& idx) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(idx.size());
  for (int i : idx) out.push_back(pts[static_cast<size_t>(i)]);
  return out;
}

// The dense, visible model surface is the same for every descriptor: kept per process
// (keyed by the model's id, name, vertex count, resolution and views), so the arms of an
// experiment and the benchmark's learners render each model's view sphere once.
Mesh ModelSurface(const Model& model, const PipelineOptions& o, const TrainingRenderer* renderer) {
  static std::mutex mutex;
  static std::map<std::tuple<int, std::string, size_t, double, int>, std::shared_ptr<const Mesh>> cache;
  const int views = renderer ? o.model_views : 0;
  const auto key = std::make_tuple(model.id, model.name, model.mesh.positions.size(), o.model_resolution_m, views);
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = cache.find(key);
    if (it != cache.end()) return *it->second;
  }
  Mesh surface = DenseModelSurface(model.mesh, o.model_resolution_m);
  if (views > 0) {
    const double radius = std::max(0.4, 2.0 * model.info.diameter);
    surface = VisibleSurface(surface, renderer->ViewSphere(model.id, views, radius, false));
  }
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace(key, std::make_shared<const Mesh>(surface));
  return surface;
}

}  // namespace

Mesh VisibleSurface(const Mesh& dense, const std::vector<TrainingView>& views) {
  std::vector<char> seen(dense.positions.size(), 0);
  for (const TrainingView& v : views) {
    const cv::Mat& depth = v.image.depth;
    const Eigen::Isometry3f cfo = v.cam_from_obj.cast<float>();
    for (size_t i = 0; i < dense.positions.size(); ++i) {
      if (seen[i]) continue;
      const Eigen::Vector3f q = cfo * dense.positions[i];
      if (q.z() <= 0 || (cfo.linear() * dense.normals[i]).dot(q) >= 0) continue;  // behind / back-facing
      const Eigen::Vector2d px = v.image.intrinsics.Project(q.cast<double>());
      const int u = static_cast<int>(std::lround(px.x())), w = static_cast<int>(std::lround(px.y()));
      for (int dv = -1; dv <= 1 && !seen[i]; ++dv) {
        for (int du = -1; du <= 1 && !seen[i]; ++du) {
          const int x = u + du, y = w + dv;
          if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
          const float d = depth.at<float>(y, x);
          if (d > 0 && std::abs(d - q.z()) < 0.002f) seen[i] = 1;
        }
      }
    }
  }
  Mesh out = dense;
  out.triangles.clear();
  for (const Eigen::Vector3i& t : dense.triangles)
    if (seen[static_cast<size_t>(t[0])] && seen[static_cast<size_t>(t[1])] && seen[static_cast<size_t>(t[2])])
      out.triangles.push_back(t);
  // Renumber: keep referenced vertices only.
  std::vector<int> remap(out.positions.size(), -1);
  Mesh compact;
  for (Eigen::Vector3i& t : out.triangles) {
    for (int k = 0; k < 3; ++k) {
      int& r = remap[static_cast<size_t>(t[k])];
      if (r < 0) {
        r = static_cast<int>(compact.positions.size());
        compact.positions.push_back(out.positions[static_cast<size_t>(t[k])]);
        compact.normals.push_back(out.normals[static_cast<size_t>(t[k])]);
      }
      t[k] = r;
    }
  }
  compact.triangles = std::move(out.triangles);
  return compact;
}

ModelData LearnModel(const Model& model, const PipelineOptions& o, const TrainingRenderer* renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  ModelData m;
  m.obj_id = model.id;
  m.surface = ModelSurface(model, o, renderer);
  m.seed_voxel_m = VoxelForSeedCount(m.surface.positions, o.model_seeds);
  m.seeds = VoxelSeeds(m.surface.positions, m.seed_voxel_m);
  m.seed_points = Gather(m.surface.positions, m.seeds);
  m.descriptors = ComputeDescriptors(m.surface, m.seeds, o.descriptor, o.RadiusM(), o.threads, 2 * o.resolution_m);
  m.time_s = Seconds(t0);
  return m;
}

double SceneSeedVoxel(const PipelineOptions& o, std::vector<double> v) {
  if (v.empty()) return 0.005 * o.scene_seed_factor;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return o.scene_seed_factor * v[v.size() / 2];
}

Mesh SceneMesh(const SensorImage& image, const PipelineOptions& o, double* time_cloud_s) {
  const auto t0 = std::chrono::steady_clock::now();
  DepthCloudOptions dc;
  dc.normals = false;  // the mesh's area-weighted normals replace them (paper 4.1)
  const OrganizedCloud cloud = DepthToCloud(image, dc);
  if (time_cloud_s) *time_cloud_s = Seconds(t0);
  return SceneSurface(cloud, image.world_from_cam, o.scene);
}

SceneData DescribeScene(const SensorImage& image, const PipelineOptions& o, double seed_voxel_m) {
  SceneData s;
  auto t0 = std::chrono::steady_clock::now();
  s.surface = SceneMesh(image, o, &s.time_cloud_s);
  s.resolution_m = MeshResolution(s.surface);
  s.time_mesh_s = Seconds(t0) - s.time_cloud_s;
  t0 = std::chrono::steady_clock::now();
  s.seeds = VoxelSeeds(s.surface.positions, seed_voxel_m);
  s.seed_points = Gather(s.surface.positions, s.seeds);
  s.time_seeds_s = Seconds(t0);
  t0 = std::chrono::steady_clock::now();
  s.descriptors = ComputeDescriptors(s.surface, s.seeds, o.descriptor, o.RadiusM(), o.threads, 2 * o.resolution_m);
  s.time_describe_s = Seconds(t0);
  return s;
}

}  // namespace local_shape
}  // namespace testbed
