#include "detectors/local_shape/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>

#include <unistd.h>

#include "core/sha1.h"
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

namespace {

constexpr char kModelMagic[8] = {'L', 'S', 'H', 'M', 'D', '0', '0', '1'};
// Part of every cache key: bump when descriptors.cc, surface.cc or LearnModel change
// what a model's seeds or descriptors are.
constexpr int kModelCacheVersion = 1;

template <typename T>
void AppendRaw(std::string& s, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  s.append(reinterpret_cast<const char*>(&n), sizeof(n));
  if (!v.empty()) s.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

template <typename T>
void WriteVec(std::ofstream& f, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  f.write(reinterpret_cast<const char*>(&n), sizeof(n));
  if (n) f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

template <typename T>
bool ReadVec(std::ifstream& f, std::vector<T>* v) {
  std::uint64_t n = 0;
  if (!f.read(reinterpret_cast<char*>(&n), sizeof(n)) || n > (1ull << 32)) return false;
  v->resize(n);
  return n == 0 || static_cast<bool>(f.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(T))));
}

}  // namespace

std::string ModelCacheKey(const Model& model, const PipelineOptions& o, const TrainingRenderer* renderer) {
  char head[512];
  const int views = renderer ? o.model_views : 0;
  std::snprintf(head, sizeof head, "local_shape model v%d %s res %.17g model_res %.17g views %d seeds %d diameter %.17g\n",
                kModelCacheVersion, DescriptorName(o.descriptor).c_str(), o.resolution_m, o.model_resolution_m, views,
                o.model_seeds, model.info.diameter);
  std::string s = head;
  if (views > 0) {
    const CameraIntrinsics& k = renderer->Options().intrinsics;
    std::snprintf(head, sizeof head, "intrinsics %d %d %.17g %.17g %.17g %.17g\n", k.width, k.height, k.fx, k.fy, k.cx, k.cy);
    s += head;
  }
  s += "model " + std::to_string(model.id) + " " + model.name + "\n";
  AppendRaw(s, model.mesh.positions);
  AppendRaw(s, model.mesh.triangles);
  return Sha1Hex(s);
}

void SaveModelData(const ModelData& m, const std::filesystem::path& file) {
  std::filesystem::create_directories(file.parent_path());
  // Per process: two processes may train the same model at once.
  const std::filesystem::path tmp = file.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(kModelMagic, sizeof(kModelMagic));
    const std::int32_t head[3] = {m.obj_id, m.descriptors.rows, m.descriptors.cols};
    f.write(reinterpret_cast<const char*>(head), sizeof(head));
    f.write(reinterpret_cast<const char*>(&m.seed_voxel_m), sizeof(m.seed_voxel_m));
    WriteVec(f, m.seeds);
    WriteVec(f, m.seed_points);
    const cv::Mat d = m.descriptors.isContinuous() ? m.descriptors : m.descriptors.clone();
    if (d.rows > 0) f.write(reinterpret_cast<const char*>(d.ptr<float>()), static_cast<std::streamsize>(d.total() * sizeof(float)));
    if (!f) return;  // no cache then (disk full): the next Train describes again
  }
  std::filesystem::rename(tmp, file);
}

bool LoadModelData(const std::filesystem::path& file, ModelData* m) {
  std::ifstream f(file, std::ios::binary);
  char magic[8];
  if (!f || !f.read(magic, sizeof(magic)) || std::memcmp(magic, kModelMagic, sizeof(kModelMagic)) != 0) return false;
  std::int32_t head[3];
  ModelData out;
  if (!f.read(reinterpret_cast<char*>(head), sizeof(head)) || head[1] < 0 || head[2] <= 0 ||
      !f.read(reinterpret_cast<char*>(&out.seed_voxel_m), sizeof(out.seed_voxel_m)) || !ReadVec(f, &out.seeds) ||
      !ReadVec(f, &out.seed_points) || out.seeds.size() != static_cast<size_t>(head[1]) ||
      out.seed_points.size() != out.seeds.size())
    return false;
  out.obj_id = head[0];
  out.descriptors.create(head[1], head[2], CV_32F);
  if (head[1] > 0 &&
      !f.read(reinterpret_cast<char*>(out.descriptors.ptr<float>()), static_cast<std::streamsize>(out.descriptors.total() * sizeof(float))))
    return false;
  *m = std::move(out);
  return true;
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
