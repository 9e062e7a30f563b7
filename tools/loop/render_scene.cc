// One scene file rendered from every camera (see render_scene.h), as passes: the scene
// and its models -> the dataset's root files -> each camera captured, written, previewed.
#include "tools/loop/render_scene.h"

#include <set>
#include <vector>

#include <opencv2/core.hpp>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "tools/loop/files.h"
#include "tools/loop/previews.h"
#include "tools/loop/run_identity.h"
#include "tools/loop/sensor_choice.h"
#include "tools/loop/timing.h"
#include "tools/progress.h"

namespace testbed {
namespace {

// The models a scene needs: the library, plus the preset's props when given; a prop the
// library lacks is an error naming --preset.
ModelLibrary SceneModels(const RenderSceneOptions& o, const Scene& scene) {
  ModelLibrary lib = ModelLibrary::Default();
  if (!o.preset.empty()) AddPropModels(FindPreset(o.preset), &lib);
  for (const ObjectInstance& inst : scene.instances) {
    if (IsPropId(inst.obj_id) && !lib.Contains(inst.obj_id))
      throw std::invalid_argument(o.scene.string() + ": /instances: prop model " + std::to_string(inst.obj_id) +
                                  " needs --preset (the preset that generated this scene)");
  }
  return lib;
}

// Camera `ci` captured `repeat` times, written to its split, previewed; its render.json row.
nlohmann::json RenderCamera(const RenderSceneOptions& o, const CameraSpec& cam, std::size_t cameras,
                            const SensorSimulator& sim, const Scene& seen, BopWriter& writer, Progress& bar) {
  RenderOptions opt;
  opt.threads = o.threads;
  opt.normals = opt.object_coords = o.normals;
  std::vector<double> ms;
  SensorFrame sframe;
  for (int r = 0; r < o.repeat; ++r) {
    const double t0 = NowMs();
    sframe = sim.Capture(cam, opt, /*seed=*/0, /*frame_index=*/0);
    ms.push_back(NowMs() - t0);
    bar.Tick();
  }
  const TimingSummary t = Summarize(ms);
  const std::string split = cameras == 1 ? "test" : "test_" + cam.name;
  SceneWriter sw = writer.BeginScene(split, 0);
  const Frame& frame = sframe.frame;
  sw.AddSensorFrame(0, sframe, seen);
  sw.Finish();
  WritePreviews(frame, o.out / "preview", cam.name);
  nlohmann::json gts = nlohmann::json::array();
  for (const InstanceGt& g : frame.gt.instances)
    gts.push_back({{"gt_id", g.gt_id}, {"obj_id", g.obj_id}, {"px_count_all", g.px_count_all},
                   {"px_count_visib", g.px_count_visib}, {"visib_fract", g.visib_fract}});
  nlohmann::json invalid = nlohmann::json::object();
  for (int k = 0; k < kNumDepthInvalid; ++k)
    invalid[DepthInvalidName(static_cast<DepthInvalid>(k))] = cv::countNonZero(sframe.invalid_reason == k);
  return {{"name", cam.name},
          {"sensor", cam.sensor},
          {"depth_invalid", invalid},
          {"split", split},
          {"width", frame.image.intrinsics.width},
          {"height", frame.image.intrinsics.height},
          {"timing_ms", {{"repeat", t.count}, {"median", t.median_ms}, {"min", t.min_ms}, {"max", t.max_ms}}},
          {"instances", gts}};
}

}  // namespace

nlohmann::json RenderSceneFile(const RenderSceneOptions& o) {
  Scene scene = LoadScene(o.scene);
  ApplySensor(o.sensor, scene.cameras);
  if (scene.cameras.empty()) throw std::invalid_argument(o.scene.string() + ": /cameras: no camera to render");
  const ModelLibrary lib = SceneModels(o, scene);
  const bool moving = HasMotion(scene);
  Scene seen = moving ? SceneAtFrame(scene, scene.cameras.front().frame) : scene;
  Renderer renderer(lib);
  renderer.SetScene(seen);
  const BuildStats stats = renderer.Stats();

  // One simulator per camera, from its sensor preset (validated before anything is written).
  std::vector<SensorSimulator> sims;
  for (const CameraSpec& cam : scene.cameras) sims.emplace_back(renderer, LoadSensorPreset(cam.sensor));
  ClaimRunFolder(o.out, RenderRunIdentity(o));  // never into another run's or a user's folder
  BopWriter writer(o.out);
  std::set<int> used;
  for (const auto& inst : scene.instances) used.insert(inst.obj_id);
  writer.WriteModels(lib, std::vector<int>(used.begin(), used.end()));
  writer.WriteCamera(sims.front().EffectiveCamera(scene.cameras.front()).intrinsics, writer.Options().depth_scale);

  nlohmann::json cams = nlohmann::json::array();
  Progress bar("render", static_cast<long>(scene.cameras.size()) * o.repeat);
  for (std::size_t ci = 0; ci < scene.cameras.size(); ++ci) {
    const CameraSpec& cam = scene.cameras[ci];
    if (moving && ci > 0 && cam.frame != scene.cameras[ci - 1].frame) {
      seen = SceneAtFrame(scene, cam.frame);  // the time step this camera sees
      renderer.SetScene(seen);
    }
    cams.push_back(RenderCamera(o, cam, scene.cameras.size(), sims[ci], seen, writer, bar));
  }
  bar.Done();
  nlohmann::json summary = {{"scene", o.scene.string()},
                            {"out", o.out.string()},
                            {"threads", o.threads},
                            {"bvh", {{"build_ms", stats.build_ms}, {"triangles", stats.triangles},
                                     {"instances", stats.instances}, {"bytes", stats.bvh_bytes}}},
                            {"cameras", cams}};
  WriteJsonAtomic(o.out / "render.json", summary);
  return summary;
}

}  // namespace testbed
