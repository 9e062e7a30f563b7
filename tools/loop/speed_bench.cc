// The generation speed table (see speed_bench.h).
#include "tools/loop/speed_bench.h"

#include <unistd.h>

#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "core/random.h"
#include "models/mesh.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/props.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "tools/loop/generate.h"
#include "tools/loop/timing.h"

namespace testbed {
namespace {

double Median(std::vector<double> v) { return Summarize(std::move(v)).median_ms; }

// The raw Embree baseline of a case: its scene 0 in a renderer, and its first camera as
// its sensor renders it (resolution, intrinsics). Built once per case.
struct RawBaseline {
  ModelLibrary lib;
  std::unique_ptr<Renderer> renderer;
  CameraSpec cam;

  RawBaseline(const SpeedCase& c, const ScenePreset& preset, std::uint64_t seed, int threads)
      : lib(ModelLibrary::Default()) {
    AddPropModels(preset, &lib);
    const Scene scene = GenerateScene(preset, lib, SceneSeed(seed, 0));
    if (scene.cameras.empty()) throw std::runtime_error(preset.name + ": scene 0 has no camera");
    cam = scene.cameras[0];
    if (!c.sensor.empty()) cam.sensor = c.sensor;
    cam = ApplyPresetToCamera(cam, LoadSensorPreset(cam.sensor));
    renderer = std::make_unique<Renderer>(lib);
    renderer->SetScene(scene);
    renderer->RawDepth(cam, threads);  // warm-up: BVH commit, caches
  }

  // Median ms of `repeats` RawDepth calls.
  double Ms(int repeats, int threads) const {
    std::vector<double> ms;
    for (int r = 0; r < repeats; ++r) {
      const double t0 = NowMs();
      renderer->RawDepth(cam, threads);
      ms.push_back(NowMs() - t0);
    }
    return Median(ms);
  }
};

std::string CaseName(const SpeedCase& c) { return c.preset + "_" + (c.sensor.empty() ? "own" : c.sensor); }

// The runs of one case: each a fresh dataset folder, removed after unless kept.
nlohmann::json RunCase(const SpeedBenchOptions& o, std::size_t index) {
  const SpeedCase& c = o.cases[index];
  GenerateOptions g;
  g.preset = FindPreset(c.preset);
  g.scenes = o.scenes;
  g.seed = o.seed;
  g.sensor = c.sensor;
  g.png_level = o.png_level;
  g.threads = o.threads;
  g.progress = false;
  if (std::string error; !g.IsValid(&error)) throw std::invalid_argument(error);
  nlohmann::json runs = nlohmann::json::array();
  std::vector<double> fps, frame_ms, raw_ms;
  std::map<std::string, std::vector<double>> shares;
  const RawBaseline baseline(c, g.preset, o.seed, o.threads);
  for (int r = 0; r < o.runs; ++r) {
    raw_ms.push_back(baseline.Ms(o.raw_repeats, o.threads));
    g.out = o.work_dir / (CaseName(c) + "_" + std::to_string(r));
    std::filesystem::remove_all(g.out);
    const GenerateResult res = GenerateDataset(g);
    if (!o.keep_datasets) std::filesystem::remove_all(g.out);
    fps.push_back(res.frames_per_s);
    frame_ms.push_back(res.frames_per_s > 0 ? 1000.0 / res.frames_per_s : 0.0);
    for (const auto& [part, v] : res.timing["share"].items()) shares[part].push_back(v.get<double>());
    runs.push_back(res.timing);
    if (o.on_run) o.on_run(index, r, res.timing);
  }
  nlohmann::json share = nlohmann::json::object();
  for (const auto& [part, v] : shares) share[part] = Median(v);
  const double frame = Median(frame_ms), raw = Median(raw_ms);
  return {{"preset", g.preset.name},
          {"sensor", c.sensor},
          {"frames_per_s", Median(fps)},
          {"frame_ms", frame},
          {"share", share},
          {"raw_embree_depth_ms", raw},
          {"ratio_to_raw", raw > 0 ? frame / raw : 0.0},
          {"runs", runs}};
}

// Median ms of `repeats` calls of f.
template <typename F>
double MedianMs(int repeats, F&& f) {
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = NowMs();
    f();
    ms.push_back(NowMs() - t0);
  }
  return Median(ms);
}

// `base` with its instances copied to `count` (cycling over the originals' models).
Scene WithInstances(const Scene& base, int count, std::uint64_t seed) {
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const ObjectInstance& inst : base.instances) {
    lo = lo.cwiseMin(inst.world_from_obj.translation().head<2>());
    hi = hi.cwiseMax(inst.world_from_obj.translation().head<2>());
  }
  const Eigen::Vector2d centre = 0.5 * (lo + hi), half = 0.75 * (hi - lo) + Eigen::Vector2d(0.05, 0.05);
  Scene scene = base;
  scene.instances.clear();
  RandomStream rng(HashKey({seed, 0xC057ull, static_cast<std::uint64_t>(count)}));
  for (int k = 0; k < count; ++k) {
    ObjectInstance inst = base.instances[static_cast<std::size_t>(k) % base.instances.size()];
    if (k >= static_cast<int>(base.instances.size())) {
      const Eigen::Vector3d t = inst.world_from_obj.translation();
      inst.world_from_obj.linear() =
          Eigen::AngleAxisd(rng.Uniform(0, 6.283185307179586), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
          inst.world_from_obj.linear();
      inst.world_from_obj.translation() = Eigen::Vector3d(centre.x() + rng.Uniform(-half.x(), half.x()),
                                                          centre.y() + rng.Uniform(-half.y(), half.y()), t.z());
    }
    scene.instances.push_back(inst);
  }
  return scene;
}

// Resident memory of this process now (/proc/self/statm), bytes; 0 where unknown.
long ResidentBytes() {
  long pages = 0, resident = 0;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return resident * ::sysconf(_SC_PAGESIZE);
}

// Distinct triangles of the models `scene` places (each model once).
long UniqueTriangles(const Scene& scene, const ModelLibrary& lib) {
  std::set<int> ids;
  for (const ObjectInstance& inst : scene.instances) ids.insert(inst.obj_id);
  long n = 0;
  for (int id : ids) n += static_cast<long>(lib.Get(id)->mesh.triangles.size());
  return n;
}

// `base` with every model it places replaced by a copy (ids from 100000 up) whose mesh is
// midpoint-subdivided until the scene's distinct triangles reach `target`: the same
// instances, the same surfaces and picture, `target` triangles for Embree. Levels go up
// one model at a time, the model with the fewest triangles first.
Scene WithSubdividedModels(const Scene& base, long target, ModelLibrary* lib) {
  std::map<int, int> level;
  for (const ObjectInstance& inst : base.instances) level[inst.obj_id] = 0;
  auto tris = [&](int id, int l) { return static_cast<long>(lib->Get(id)->mesh.triangles.size()) << (2 * l); };
  auto total = [&] {
    long n = 0;
    for (const auto& [id, l] : level) n += tris(id, l);
    return n;
  };
  while (total() < target) {
    int pick = level.begin()->first;
    for (const auto& [id, l] : level) {
      if (tris(id, l) < tris(pick, level[pick])) pick = id;
    }
    ++level[pick];
  }
  Scene scene = base;
  for (const auto& [id, l] : level) {
    const int nid = 100000 + id * 16 + l;
    if (lib->Contains(nid)) continue;
    Model m = *lib->Get(id);
    for (int k = 0; k < l; ++k) m.mesh = SubdivideMidpoint(m.mesh);
    m.id = nid;
    m.name += "_subdivided" + std::to_string(l);
    lib->Add(std::move(m));
  }
  for (ObjectInstance& inst : scene.instances) {
    const int l = level.at(inst.obj_id);
    inst.obj_id = 100000 + inst.obj_id * 16 + l;
  }
  return scene;
}

// Render (full) and RawDepth medians, and their ratio.
nlohmann::json FramePoint(const Renderer& renderer, const CameraSpec& cam, int repeats, int threads) {
  RenderOptions ropt;
  ropt.threads = threads;
  renderer.Render(cam, ropt);  // warm-up
  const double render = MedianMs(repeats, [&] { renderer.Render(cam, ropt); });
  const double raw = MedianMs(repeats, [&] { renderer.RawDepth(cam, threads); });
  return {{"render_ms", render}, {"raw_ms", raw}, {"ratio_to_raw", raw > 0 ? render / raw : 0.0}};
}

// The unique-triangle points of RunCostGrowth, with the original scene's frame first.
nlohmann::json UniqueTrianglePoints(const CostGrowthOptions& o, const Scene& base, const CameraSpec& cam,
                                    ModelLibrary* lib, Renderer* renderer) {
  renderer->SetScene(base);
  const double base_ms = FramePoint(*renderer, cam, o.repeats, o.threads)["render_ms"].get<double>();
  nlohmann::json points = nlohmann::json::array();
  for (long target : o.unique_triangles) {
    const Scene scene = WithSubdividedModels(base, target, lib);
    const double set_ms = MedianMs(1, [&] { renderer->SetScene(scene); });
    nlohmann::json p = FramePoint(*renderer, cam, o.repeats, o.threads);
    p["target"] = target;
    p["unique_triangles"] = UniqueTriangles(scene, *lib);
    p["instances"] = scene.instances.size();
    p["set_scene_ms"] = set_ms;
    p["bvh_bytes"] = renderer->Stats().bvh_bytes;
    p["rss_bytes"] = ResidentBytes();
    p["original_render_ms"] = base_ms;
    p["ratio_to_original"] = base_ms > 0 ? p["render_ms"].get<double>() / base_ms : 0.0;
    points.push_back(p);
  }
  return points;
}

}  // namespace

bool CostGrowthOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  for (int n : instances) {
    if (n < 1) return fail("instances: " + std::to_string(n) + ": must be >= 1");
  }
  for (long n : unique_triangles) {
    if (n < 1) return fail("unique_triangles: " + std::to_string(n) + ": must be >= 1");
  }
  for (const auto& [w, h] : resolutions) {
    if (w < 1 || h < 1) return fail("resolutions: " + std::to_string(w) + "x" + std::to_string(h) + ": must be >= 1x1");
  }
  if (repeats < 1) return fail("repeats = " + std::to_string(repeats) + ": must be >= 1");
  if (threads < 0) return fail("threads = " + std::to_string(threads) + ": must be >= 0");
  return true;
}

nlohmann::json RunCostGrowth(const CostGrowthOptions& o) {
  if (std::string error; !o.IsValid(&error)) throw std::invalid_argument("CostGrowthOptions." + error);
  const ScenePreset preset = FindPreset(o.preset);
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  const Scene base = GenerateScene(preset, lib, SceneSeed(o.seed, 0));
  if (base.cameras.empty() || base.instances.empty()) {
    throw std::runtime_error(preset.name + ": scene 0 needs a camera and an instance");
  }
  const CameraSpec cam0 = base.cameras[0];
  Renderer renderer(lib);
  nlohmann::json by_count = nlohmann::json::array(), by_resolution = nlohmann::json::array();
  for (int n : o.instances) {
    const Scene scene = WithInstances(base, n, o.seed);
    const double set_ms = MedianMs(1, [&] { renderer.SetScene(scene); });
    nlohmann::json p = FramePoint(renderer, cam0, o.repeats, o.threads);
    const BuildStats stats = renderer.Stats();
    p["count"] = n;
    p["set_scene_ms"] = set_ms;
    p["triangles"] = stats.triangles;
    p["bvh_bytes"] = stats.bvh_bytes;
    p["rss_bytes"] = ResidentBytes();
    by_count.push_back(p);
  }
  nlohmann::json by_unique = UniqueTrianglePoints(o, base, cam0, &lib, &renderer);
  renderer.SetScene(base);
  for (const auto& [w, h] : o.resolutions) {
    CameraSpec cam = cam0;
    const double scale = static_cast<double>(w) / cam0.intrinsics.width;
    cam.intrinsics.fx *= scale;
    cam.intrinsics.fy *= scale;
    cam.intrinsics.width = w;
    cam.intrinsics.height = h;
    cam.intrinsics.cx = 0.5 * (w - 1);
    cam.intrinsics.cy = 0.5 * (h - 1);
    nlohmann::json p = FramePoint(renderer, cam, o.repeats, o.threads);
    p["width"] = w;
    p["height"] = h;
    p["ns_per_pixel"] = p["render_ms"].get<double>() * 1e6 / (static_cast<double>(w) * h);
    by_resolution.push_back(p);
  }
  return {{"preset", preset.name},
          {"instances", by_count},
          {"unique_triangles", by_unique},
          {"resolution", by_resolution}};
}

std::vector<SpeedCase> DefaultSpeedCases() {
  return {{"tabletop_basic", "ideal"},
          {"textured_groceries", "kinect_v1"},
          {"tools_textureless", "kinect_v1"},
          {"tabletop_quarter_sphere", "structured_light_hq"}};
}

bool SpeedBenchOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (cases.empty()) return fail("cases: must not be empty");
  if (scenes < 1) return fail("scenes = " + std::to_string(scenes) + ": must be >= 1");
  if (runs < 1) return fail("runs = " + std::to_string(runs) + ": must be >= 1");
  if (threads < 0) return fail("threads = " + std::to_string(threads) + ": must be >= 0");
  if (png_level < 0 || png_level > 9) return fail("png_level = " + std::to_string(png_level) + ": must be in [0, 9]");
  if (raw_repeats < 1) return fail("raw_repeats = " + std::to_string(raw_repeats) + ": must be >= 1");
  if (work_dir.empty()) return fail("work_dir: required");
  return true;
}

nlohmann::json RunSpeedBench(const SpeedBenchOptions& o) {
  if (std::string error; !o.IsValid(&error)) throw std::invalid_argument("SpeedBenchOptions." + error);
  for (const SpeedCase& c : o.cases) FindPreset(c.preset);  // every name checked before any work
  std::filesystem::create_directories(o.work_dir);
  nlohmann::json cases = nlohmann::json::array();
  for (std::size_t k = 0; k < o.cases.size(); ++k) cases.push_back(RunCase(o, k));
  return {{"scenes", o.scenes}, {"runs", o.runs},           {"seed", o.seed},
          {"threads", o.threads}, {"png_level", o.png_level}, {"cases", cases}};
}

}  // namespace testbed
