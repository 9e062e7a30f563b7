// testbed render --scene S.json --out DIR: one scene file, every camera of its rig.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>

#include <opencv2/core.hpp>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/previews.h"
#include "tools/progress.h"
#include "tools/sensor_choice.h"
#include "tools/timing.h"

namespace testbed {

int RunRender(int argc, char** argv) {
  CLI::App app{"Render one scene file from every camera of its rig. Writes a one-scene BOP "
               "dataset (split test, or test_CAMERA for rigs of several cameras), preview "
               "PNGs and render.json with ground truth counts and timing.",
               "testbed render"};
  std::string scene_path, out_dir, sensor, preset_name;
  int repeat = 1, threads = 0;
  bool normals = false;
  app.add_option("--scene", scene_path, "scene JSON file")->required();
  app.add_option("--out", out_dir, "output folder")->required();
  app.add_option("--sensor", sensor, "sensor model for every camera (name or file)");
  app.add_option("--preset", preset_name,
                 "preset (name or file) that generated the scene: adds its prop models (bin "
                 "walls, floor, person, corridor; ids 900-999)");
  app.add_option("--repeat", repeat, "render each frame N times and report timing")
      ->check(CLI::Range(1, 100000000));
  app.add_flag("--normals", normals, "also render normals and object coordinates (timing)");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  Scene scene = LoadScene(scene_path);
  ApplySensor(sensor, scene.cameras);
  if (scene.cameras.empty()) throw std::invalid_argument(scene_path + ": /cameras: no camera to render");
  ModelLibrary lib = ModelLibrary::Default();
  if (!preset_name.empty()) AddPropModels(FindPreset(preset_name), &lib);
  for (const ObjectInstance& inst : scene.instances) {
    if (IsPropId(inst.obj_id) && !lib.Contains(inst.obj_id))
      throw std::invalid_argument(scene_path + ": /instances: prop model " +
                                  std::to_string(inst.obj_id) +
                                  " needs --preset (the preset that generated this scene)");
  }
  const bool moving = HasMotion(scene);
  Scene seen = moving ? SceneAtFrame(scene, scene.cameras.front().frame) : scene;
  Renderer renderer(lib);
  renderer.SetScene(seen);
  const BuildStats stats = renderer.Stats();

  RenderOptions opt;
  opt.threads = threads;
  opt.normals = opt.object_coords = normals;

  const std::filesystem::path out(out_dir);
  BopWriter writer(out);
  std::set<int> used;
  for (const auto& inst : scene.instances) used.insert(inst.obj_id);
  writer.WriteModels(lib, std::vector<int>(used.begin(), used.end()));
  // One simulator per camera, from its sensor preset (validated before any rendering).
  std::vector<SensorSimulator> sims;
  for (const CameraSpec& cam : scene.cameras) sims.emplace_back(renderer, LoadSensorPreset(cam.sensor));
  writer.WriteCamera(sims.front().EffectiveCamera(scene.cameras.front()).intrinsics,
                     writer.Options().depth_scale);

  nlohmann::json cams = nlohmann::json::array();
  Progress bar("render", static_cast<long>(scene.cameras.size()) * repeat);
  for (std::size_t ci = 0; ci < scene.cameras.size(); ++ci) {
    const CameraSpec& cam = scene.cameras[ci];
    if (moving && ci > 0 && cam.frame != scene.cameras[ci - 1].frame) {
      seen = SceneAtFrame(scene, cam.frame);  // the time step this camera sees
      renderer.SetScene(seen);
    }
    std::vector<double> ms;
    SensorFrame sframe;
    for (int r = 0; r < repeat; ++r) {
      const double t0 = NowMs();
      sframe = sims[ci].Capture(cam, opt, /*seed=*/0, /*frame_index=*/0);
      ms.push_back(NowMs() - t0);
      bar.Tick();
    }
    const TimingSummary t = Summarize(ms);
    const std::string split = scene.cameras.size() == 1 ? "test" : "test_" + cam.name;
    SceneWriter sw = writer.BeginScene(split, 0);
    const Frame& frame = sframe.frame;
    sw.AddSensorFrame(0, sframe, seen);
    sw.Finish();
    WritePreviews(frame, out / "preview", cam.name);
    nlohmann::json gts = nlohmann::json::array();
    for (const InstanceGt& g : frame.gt.instances)
      gts.push_back({{"gt_id", g.gt_id}, {"obj_id", g.obj_id}, {"px_count_all", g.px_count_all},
                     {"px_count_visib", g.px_count_visib}, {"visib_fract", g.visib_fract}});
    nlohmann::json invalid = nlohmann::json::object();
    for (int k = 0; k < kNumDepthInvalid; ++k)
      invalid[DepthInvalidName(static_cast<DepthInvalid>(k))] =
          cv::countNonZero(sframe.invalid_reason == k);
    cams.push_back({{"name", cam.name},
                    {"sensor", cam.sensor},
                    {"depth_invalid", invalid},
                    {"split", split},
                    {"width", frame.image.intrinsics.width},
                    {"height", frame.image.intrinsics.height},
                    {"timing_ms", {{"repeat", t.count}, {"median", t.median_ms},
                                   {"min", t.min_ms}, {"max", t.max_ms}}},
                    {"instances", gts}});
  }
  bar.Done();
  nlohmann::json summary = {{"scene", scene_path},
                            {"out", out.string()},
                            {"threads", threads},
                            {"bvh", {{"build_ms", stats.build_ms}, {"triangles", stats.triangles},
                                     {"instances", stats.instances}, {"bytes", stats.bvh_bytes}}},
                            {"cameras", cams}};
  WriteJsonAtomic(out / "render.json", summary);
  for (const auto& c : cams)
    std::printf("%s: %dx%d, %zu instances, %.2f ms median over %d (min %.2f, max %.2f)\n",
                c["name"].get<std::string>().c_str(), c["width"].get<int>(), c["height"].get<int>(),
                c["instances"].size(), c["timing_ms"]["median"].get<double>(),
                c["timing_ms"]["repeat"].get<int>(), c["timing_ms"]["min"].get<double>(),
                c["timing_ms"]["max"].get<double>());
  std::printf("wrote %s (BOP dataset, previews in preview/, summary in render.json)\n", out.c_str());
  return 0;
}

}  // namespace testbed
