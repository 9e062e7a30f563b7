// The generation speed table (see speed_bench.h).
#include "tools/loop/speed_bench.h"

#include <map>
#include <stdexcept>

#include "core/random.h"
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

// Median ms of `repeats` RawDepth calls on the first camera of the case's scene 0, as
// its sensor renders it (resolution, intrinsics).
double RawDepthMs(const SpeedCase& c, const ScenePreset& preset, std::uint64_t seed, int threads,
                  int repeats) {
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  const Scene scene = GenerateScene(preset, lib, SceneSeed(seed, 0));
  if (scene.cameras.empty()) throw std::runtime_error(preset.name + ": scene 0 has no camera");
  CameraSpec cam = scene.cameras[0];
  if (!c.sensor.empty()) cam.sensor = c.sensor;
  cam = ApplyPresetToCamera(cam, LoadSensorPreset(cam.sensor));
  Renderer renderer(lib);
  renderer.SetScene(scene);
  renderer.RawDepth(cam, threads);  // warm-up: BVH commit, caches
  std::vector<double> ms;
  for (int r = 0; r < repeats; ++r) {
    const double t0 = NowMs();
    renderer.RawDepth(cam, threads);
    ms.push_back(NowMs() - t0);
  }
  return Median(ms);
}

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
  for (int r = 0; r < o.runs; ++r) {
    raw_ms.push_back(RawDepthMs(c, g.preset, o.seed, o.threads, o.raw_repeats));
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

}  // namespace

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
