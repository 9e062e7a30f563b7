#include "detectors/training_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/random.h"
#include "scenes/generators.h"
#include "sim/renderer.h"

namespace testbed {

TrainingRenderer::TrainingRenderer(const ModelLibrary& library, TrainingRenderOptions options)
    : library_(library), options_(std::move(options)),
      renderer_(std::make_unique<Renderer>(library)) {}

TrainingRenderer::~TrainingRenderer() = default;

namespace {
Eigen::Vector3d BoxCentre(const Model& m) {
  return m.info.min + 0.5 * m.info.size;
}
}  // namespace

TrainingView TrainingRenderer::Render(int obj_id, const Eigen::Isometry3d& world_from_cam) const {
  library_.Get(obj_id);  // throws on an unknown id
  Scene scene;
  scene.name = "training_obj_" + std::to_string(obj_id);
  scene.instances.push_back({obj_id, Eigen::Isometry3d::Identity(), true});
  scene.support.enabled = false;
  scene.background = options_.background;
  scene.ambient = options_.ambient;
  Light light;
  light.direction = world_from_cam.linear() * Eigen::Vector3d::UnitZ();  // headlight
  light.intensity = 0.7;
  scene.lights = {light};
  CameraSpec cam;
  cam.name = "train";
  cam.intrinsics = options_.intrinsics;
  cam.world_from_cam = world_from_cam;
  scene.cameras = {cam};
  RenderOptions ro;
  ro.ground_truth = true;
  ro.threads = options_.threads;
  Frame f;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    renderer_->SetScene(scene);
    f = renderer_->Render(cam, ro);
  }
  TrainingView v;
  v.obj_id = obj_id;
  v.image = std::move(f.image);
  if (!f.gt.instances.empty()) v.mask = f.gt.instances[0].mask_visib;
  v.cam_from_obj = world_from_cam.inverse();
  return v;
}

std::vector<TrainingView> TrainingRenderer::ViewSphere(int obj_id, int n, double radius,
                                                       bool hemisphere) const {
  const Eigen::Vector3d c = BoxCentre(*library_.Get(obj_id));
  std::vector<TrainingView> out;
  for (const Eigen::Isometry3d& w : SampleViewSphere(n, radius, c, hemisphere)) {
    out.push_back(Render(obj_id, w));
  }
  return out;
}

std::vector<TrainingView> TrainingRenderer::Turntable(int obj_id, int n, double elevation_deg,
                                                      double distance) const {
  const Eigen::Vector3d c = BoxCentre(*library_.Get(obj_id));
  std::vector<TrainingView> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d eye = EyeFromSpherical(c, distance, elevation_deg, 360.0 * i / n);
    out.push_back(Render(obj_id, LookAt(eye, c)));
  }
  return out;
}

std::string TrainingRenderer::CacheKey(const std::string& detector_name,
                                       const std::string& params_json,
                                       std::vector<int> model_ids) const {
  std::sort(model_ids.begin(), model_ids.end());
  model_ids.erase(std::unique(model_ids.begin(), model_ids.end()), model_ids.end());
  std::uint64_t h = 0xCBF29CE484222325ull;  // FNV-1a over the strings, then mixed
  auto add_bytes = [&](const std::string& s) {
    for (unsigned char ch : s) h = (h ^ ch) * 0x100000001B3ull;
    h = HashKey({h, s.size()});
  };
  add_bytes(detector_name);
  add_bytes(params_json);
  for (int id : model_ids) {
    const auto m = library_.Get(id);
    h = HashKey({h, static_cast<std::uint64_t>(id), m->mesh.positions.size(),
                 m->mesh.triangles.size()});
  }
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::filesystem::path TrainingRenderer::CacheRoot() const {
  if (!options_.cache_root.empty()) return options_.cache_root;
  if (const char* env = std::getenv("TESTBED_CACHE"); env && *env) return env;
  return std::filesystem::temp_directory_path() / "testbed_cache";
}

std::filesystem::path TrainingRenderer::CachePath(const std::string& detector_name,
                                                  const std::string& params_json,
                                                  const std::vector<int>& model_ids) const {
  const std::filesystem::path p =
      CacheRoot() / detector_name / CacheKey(detector_name, params_json, model_ids);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace testbed
