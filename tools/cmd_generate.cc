// testbed generate --preset P --scenes N --seed K --out DIR: a BOP dataset of generated
// scenes. Scene i uses SceneSeed(K, i), so any shard (--shard i/n takes the scenes with
// index % n == i) is produced alone. Finished scenes are skipped on a rerun; a scene
// interrupted half-way stays in a *.partial folder that readers ignore and is redone.
//
// Statistics: every scene folder gets scene_stats.json (objects, knob values drawn for the
// scene, per image: clutter as paper 000 measures it, camera distance / elevation, each
// target's visib_fract and distance; with the preset's "visib_fract", the occlusion
// targeting attempts). ROOT/stats.json aggregates every complete scene on disk (so a
// resumed, sharded or merged run writes the same file): counts, histograms of objects per
// scene and of visib_fract, clutter, distances, and the preset's knobs.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>

#include "models/model_library.h"
#include "core/random.h"
#include "scenes/generators.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/occlusion_targeting.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "sim/scene_stats.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/dataset_common.h"
#include "tools/progress.h"
#include "tools/sensor_choice.h"
#include "tools/timing.h"

namespace testbed {
namespace {

std::uintmax_t FolderBytes(const std::filesystem::path& dir) {
  std::uintmax_t bytes = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) bytes += e.file_size();
  return bytes;
}

nlohmann::json RangeJson(const Range& r) { return {{"min", r.min}, {"max", r.max}}; }
nlohmann::json RangeJson(const IntRange& r) { return {{"min", r.min}, {"max", r.max}}; }

// The generator knobs of a preset, for stats.json.
nlohmann::json KnobsJson(const ScenePreset& p) {
  nlohmann::json k = {
      {"preset", p.name},
      {"generator", p.generator},
      {"objects", p.objects},
      {"num_objects", RangeJson(p.num_objects)},
      {"duplicates", RangeJson(p.duplicates)},
      {"distractors", p.distractors},
      {"num_distractors", RangeJson(p.num_distractors)},
      {"placement", p.drop ? "drop" : "upright"},
      {"bin", p.physics.bin},
      {"support_texture", p.support.texture},
      {"support_textures", p.support_textures},
      {"placement_area", {p.placement_size_x, p.placement_size_y}},
      {"ambient", RangeJson(p.ambient)},
      {"random_lights", p.random_lights},
      {"rig", p.rig.name},
      {"camera_distance", RangeJson(p.camera.view.distance)},
      {"camera_elevation_deg", RangeJson(p.camera.view.elevation_deg)},
      {"sensor", p.camera.sensor},
      {"frames_per_scene", p.frames_per_scene}};
  if (!p.camera.rig_sensors.empty()) {
    nlohmann::json rs = nlohmann::json::array();
    for (const RigSensorPreset& r : p.camera.rig_sensors) {
      rs.push_back({{"name", r.name}, {"sensor", r.sensor}});
    }
    k["rig_sensors"] = rs;
  }
  if (p.random_lights) {
    k["lights"] = {{"count", RangeJson(p.light_randomization.count)},
                   {"elevation_deg", RangeJson(p.light_randomization.elevation_deg)},
                   {"intensity", RangeJson(p.light_randomization.intensity)}};
  } else {
    k["lights"] = {{"count", p.lights.size()}};
  }
  if (p.target_visib) k["visib_fract"] = RangeJson(p.visib_fract);
  return k;
}

}  // namespace

nlohmann::json SceneStatsJson(int scene_id, std::uint64_t scene_seed, const Scene& scene,
                              const std::vector<FrameStats>& frames,
                              const OcclusionTargetingResult* targeting) {
  int targets = 0, duplicates = 0;  // duplicates: target instances of an id seen before
  std::set<int> target_ids;
  for (const ObjectInstance& inst : scene.instances) {
    targets += inst.is_target;
    if (inst.is_target && !target_ids.insert(inst.obj_id).second) ++duplicates;
  }
  nlohmann::json lights = nlohmann::json::array();
  for (const Light& l : scene.lights) {
    lights.push_back({{"type", l.type == Light::Type::kPoint ? "point" : "directional"},
                      {"direction", {l.direction.x(), l.direction.y(), l.direction.z()}},
                      {"intensity", l.intensity}});
  }
  nlohmann::json j = {
      {"scene_id", scene_id},
      {"scene_seed", scene_seed},
      {"objects", scene.instances.size()},
      {"targets", targets},
      {"distractors", static_cast<int>(scene.instances.size()) - targets},
      {"knobs", {{"support_texture", scene.support.texture},
                 {"background", {scene.background.x(), scene.background.y(), scene.background.z()}},
                 {"ambient", scene.ambient},
                 {"duplicates", duplicates},
                 {"lights", lights}}}};
  if (targeting) {
    j["occlusion_targeting"] = {{"attempts", targeting->attempts},
                                {"chosen", targeting->chosen},
                                {"in_range", targeting->in_range},
                                {"fraction_in_range", targeting->fraction_in_range}};
  }
  nlohmann::json fr = nlohmann::json::array();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const FrameStats& f = frames[k];
    nlohmann::json t = nlohmann::json::array();
    for (const TargetStats& ts : f.target_stats) {
      t.push_back({{"gt_id", ts.gt_id}, {"obj_id", ts.obj_id}, {"visib_fract", ts.visib_fract},
                   {"distance", ts.distance}, {"in_view", ts.in_view}});
    }
    nlohmann::json fj = {{"im_id", k},
                         {"camera_distance", f.camera_distance},
                         {"camera_elevation_deg", f.camera_elevation_deg},
                         {"targets", t}};
    if (f.has_clutter) {
      fj["clutter"] = f.clutter.fraction;
      fj["edge_pixels"] = f.clutter.edge_pixels;
    }
    fr.push_back(fj);
  }
  j["frames"] = fr;
  return j;
}

namespace {

struct Summary {
  double n = 0, sum = 0, min = 0, max = 0;
  std::vector<double> values;
  void Add(double v) {
    min = n == 0 ? v : std::min(min, v);
    max = n == 0 ? v : std::max(max, v);
    ++n;
    sum += v;
    values.push_back(v);
  }
  nlohmann::json Json() const {
    if (n == 0) return nullptr;
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    return {{"count", values.size()}, {"mean", sum / n}, {"min", min}, {"max", max},
            {"median", v[v.size() / 2]}};
  }
};

}  // namespace

namespace {
// The statistics of one split over every complete scene on disk (stats.json minus knobs).
nlohmann::json SplitStats(const std::filesystem::path& root, const std::string& split) {
  BopReader reader(root);
  int scenes = 0, images = 0, without_stats = 0;
  std::map<int, int> objects_hist;
  std::vector<int> visib_hist(10, 0);
  Summary clutter, target_distance, camera_distance, camera_elevation, visib, targets_per_image;
  int out_of_view = 0, targeting_in_range = 0, targeting_scenes = 0;
  for (int scene_id : reader.Scenes(split)) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", scene_id);
    const std::filesystem::path file = root / split / name / "scene_stats.json";
    if (!std::filesystem::exists(file)) {
      ++without_stats;
      continue;
    }
    std::ifstream in(file);
    const nlohmann::json j = nlohmann::json::parse(in);
    ++scenes;
    ++objects_hist[j.at("objects").get<int>()];
    if (j.contains("occlusion_targeting")) {
      ++targeting_scenes;
      targeting_in_range += j["occlusion_targeting"].at("in_range").get<bool>();
    }
    for (const auto& f : j.at("frames")) {
      ++images;
      if (f.contains("clutter")) clutter.Add(f["clutter"].get<double>());
      camera_distance.Add(f.at("camera_distance").get<double>());
      camera_elevation.Add(f.at("camera_elevation_deg").get<double>());
      targets_per_image.Add(static_cast<double>(f.at("targets").size()));
      for (const auto& t : f.at("targets")) {
        if (!t.at("in_view").get<bool>()) {
          ++out_of_view;
          continue;
        }
        const double v = t.at("visib_fract").get<double>();
        visib.Add(v);
        ++visib_hist[std::min(9, static_cast<int>(v * 10))];
        target_distance.Add(t.at("distance").get<double>());
      }
    }
  }
  nlohmann::json hist = nlohmann::json::object();
  for (const auto& [n, c] : objects_hist) hist[std::to_string(n)] = c;
  nlohmann::json j = {
      {"scenes", scenes},
      {"images", images},
      {"scenes_without_stats", without_stats},
      {"objects_per_scene_histogram", hist},
      {"targets_per_image", targets_per_image.Json()},
      {"targets_out_of_view", out_of_view},
      {"visib_fract", visib.Json()},
      {"visib_fract_histogram", {{"bins", {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}},
                                 {"counts", visib_hist}}},
      {"clutter", clutter.Json()},
      {"target_distance", target_distance.Json()},
      {"camera_distance", camera_distance.Json()},
      {"camera_elevation_deg", camera_elevation.Json()}};
  if (targeting_scenes > 0) {
    j["occlusion_targeting"] = {{"scenes", targeting_scenes}, {"scenes_in_range", targeting_in_range}};
  }
  return j;
}
}  // namespace

// ROOT/stats.json over every complete scene on disk (declared again in cmd_merge.cc). One
// split: its statistics and the knobs at the top level; several (a multi-sensor rig):
// {"knobs": ..., "splits": {split: statistics}}.
void WriteDatasetStats(const std::filesystem::path& root, const std::vector<std::string>& splits,
                       const nlohmann::json& knobs) {
  nlohmann::json j;
  if (splits.size() == 1) {
    j = SplitStats(root, splits[0]);
  } else {
    j["splits"] = nlohmann::json::object();
    for (const std::string& split : splits) j["splits"][split] = SplitStats(root, split);
  }
  j["knobs"] = knobs;
  WriteJsonAtomic(root / "stats.json", j);
}

// test_targets_bop19.json for split "test" (and any split not named test_*); for a
// sensor's split test_{type}: test_targets_bop19_{type}.json.
std::string TargetsFileName(const std::string& split) {
  if (split.rfind("test_", 0) == 0 && split.size() > 5) {
    return "test_targets_bop19_" + split.substr(5) + ".json";
  }
  return "test_targets_bop19.json";
}

// Distractors are written to scene_gt.json too (gt_id = scene instance index), so the
// scene's own scene.json says which instances are targets (tools/dataset_common.h).
void WriteAllTargets(const BopWriter& writer, const std::string& split) {
  BopReader reader(writer.Root());
  std::vector<BopTarget> targets;
  for (int scene_id : reader.Scenes(split)) {
    const BopScene s = reader.LoadScene(split, scene_id);
    std::vector<bool> is_target;
    if (std::filesystem::exists(s.dir / "scene.json")) {
      const Scene scene = LoadScene(s.dir / "scene.json");
      for (const ObjectInstance& inst : scene.instances) is_target.push_back(inst.is_target);
    }
    for (const auto& [im_id, image] : s.images) {
      std::map<int, int> counts;
      for (const BopGt& g : image.gts) {
        const bool target = g.gt_id >= static_cast<int>(is_target.size()) || is_target[g.gt_id];
        if (target && g.visib_fract >= 0.1) ++counts[g.obj_id];
      }
      for (const auto& [obj_id, n] : counts) targets.push_back({scene_id, im_id, obj_id, n});
    }
  }
  writer.WriteTargets(targets, TargetsFileName(split));
}

int RunGenerate(int argc, char** argv) {
  CLI::App app{"Write a BOP dataset of generated scenes (split test): rgb, depth, masks, "
               "scene_camera / scene_gt / scene_gt_info / scene_gt_coco JSON, models/, "
               "camera.json, test_targets_bop19.json, and generate.json with statistics.",
               "testbed generate"};
  std::string preset_name, out_dir, sensor, shard_arg;
  int scenes = 1, threads = 0, png_level = 1;
  std::uint64_t seed = 0;
  app.add_option("--preset", preset_name, "preset name (assets/scenes/NAME.json) or JSON file")
      ->required();
  app.add_option("--scenes", scenes, "number of scenes in the whole run")->check(CLI::Range(1, 100000000));
  app.add_option("--seed", seed, "run seed; scene i uses SceneSeed(seed, i)");
  app.add_option("--out", out_dir, "dataset folder")->required();
  app.add_option("--sensor", sensor, "sensor model for every camera (name or file)");
  app.add_option("--shard", shard_arg, "i/n: only scenes with index % n == i");
  app.add_option("--png-level", png_level, "PNG compression level 0-9")->check(CLI::Range(0, 9));
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  const Shard shard = ParseShard(shard_arg);

  const ScenePreset preset = FindPreset(preset_name);
  const std::vector<RigSensorPreset>& rig_sensors = preset.camera.rig_sensors;
  if (!rig_sensors.empty() && !sensor.empty()) {
    throw std::invalid_argument("--sensor: preset " + preset.name +
                                " has a multi-sensor rig (camera.rig_sensors); each rig "
                                "sensor names its own sensor model");
  }
  std::vector<CameraSpec> probe(1);
  ApplySensor(sensor, probe);  // validates the name before any work
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);  // bin walls, person, corridor, ... (non-target props)

  BopWriterOptions wopt;
  wopt.png_compression = png_level;
  wopt.dataset_name = preset.name;
  BopWriter writer(out_dir, wopt);
  // One output slot per sensor: split "test" and camera.json for a single camera; for a
  // rig, split test_{name} and camera_{name}.json per sensor (camera k of a generated
  // scene belongs to slot k % slots, image k / slots).
  struct Slot {
    std::string split, camera_type;
    CameraSpec cam0;  // camera file: as the sensor preset renders it
  };
  std::vector<Slot> slots;
  {
    const std::vector<CameraSpec> cams = RigCameras(preset.camera, 0, Eigen::Isometry3d::Identity());
    for (std::size_t k = 0; k < cams.size(); ++k) {
      Slot slot;
      slot.cam0 = cams[k];
      if (rig_sensors.empty()) {
        slot.split = "test";
        if (!sensor.empty()) slot.cam0.sensor = sensor;
      } else {
        slot.camera_type = rig_sensors[k].name;
        slot.split = "test_" + slot.camera_type;
      }
      slots.push_back(slot);
    }
  }
  std::vector<std::string> splits;
  for (const Slot& slot : slots) {
    writer.WriteCamera(
        ApplyPresetToCamera(slot.cam0, LoadSensorPreset(slot.cam0.sensor)).intrinsics,
        wopt.depth_scale, slot.camera_type);
    splits.push_back(slot.split);
  }
  std::set<int> ids(preset.objects.begin(), preset.objects.end());
  ids.insert(preset.distractors.begin(), preset.distractors.end());
  for (int id : PropIds(preset)) ids.insert(id);
  writer.WriteModels(lib, std::vector<int>(ids.begin(), ids.end()));

  std::vector<int> todo;
  int skipped = 0;
  for (int i = shard.index; i < scenes; i += shard.count) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", i);
    // Complete only when every sensor's split has it (else all are redone; the output is
    // a pure function of the seed, so the rewritten splits come out identical).
    bool complete = true;
    for (const std::string& split : splits) {
      complete = complete && std::filesystem::exists(writer.Root() / split / name / "scene_gt.json");
    }
    if (complete) ++skipped;
    else todo.push_back(i);
  }

  Renderer renderer(lib);
  RenderOptions ropt;
  ropt.threads = threads;
  // Timing (ms): layout = generation without physics (incl. occlusion-targeting retries),
  // capture = render + sensor model, split by one exact re-render of each scene's first
  // camera (the probe; its own time is left out of the wall clock), stats = scene
  // statistics, write = PNG encoding + files.
  double t_gen = 0, t_physics = 0, t_capture = 0, t_render_est = 0, t_stats = 0, t_write = 0,
         t_probe = 0;
  long frames = 0;
  std::uintmax_t bytes = 0;
  std::vector<std::string> warnings;
  Progress bar("generate", static_cast<long>(todo.size()));
  const double t_start = NowMs();
  for (int i : todo) {
    double t0 = NowMs();
    const std::uint64_t scene_seed = SceneSeed(seed, static_cast<std::uint64_t>(i));
    Scene scene;
    OcclusionTargetingResult targeting;
    GenerateTiming gtiming;
    if (preset.target_visib) {
      OcclusionTargetingOptions topt;
      topt.visib_fract = preset.visib_fract;
      topt.attempts = preset.visib_attempts;
      topt.threads = threads;
      targeting = GenerateWithOcclusion(preset, lib, renderer, scene_seed, topt, &warnings);
      scene = targeting.scene;
    } else {
      scene = GenerateScene(preset, lib, scene_seed, &warnings, &gtiming);
    }
    ApplySensor(sensor, scene.cameras);
    // A moving scene (a walking person) is rendered per time step.
    const bool moving = HasMotion(scene);
    int current_frame = 0;
    Scene frame_scene = moving ? SceneAtFrame(scene, 0) : Scene{};
    renderer.SetScene(moving ? frame_scene : scene);
    double t1 = NowMs();
    t_gen += t1 - t0 - gtiming.physics_s * 1000;
    t_physics += gtiming.physics_s * 1000;
    std::vector<SceneWriter> sws;
    for (const Slot& slot : slots) sws.push_back(writer.BeginScene(slot.split, i));
    std::vector<std::vector<FrameStats>> frame_stats(slots.size());
    double render_fraction = 1;  // of the capture time, from this scene's probe
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      const std::size_t slot = k % slots.size();
      const int im_id = static_cast<int>(k / slots.size());
      if (moving && scene.cameras[k].frame != current_frame) {
        t0 = NowMs();
        current_frame = scene.cameras[k].frame;
        frame_scene = SceneAtFrame(scene, current_frame);
        renderer.SetScene(frame_scene);
        t_gen += NowMs() - t0;
      }
      const Scene& seen = moving ? frame_scene : scene;
      t0 = NowMs();
      // Sensor model of the camera's preset; noise keyed by the scene seed, the view and
      // (through the camera name) the sensor.
      const SensorSimulator simulator(renderer, LoadSensorPreset(scene.cameras[k].sensor));
      const SensorFrame sframe =
          simulator.Capture(scene.cameras[k], ropt, HashKey({scene_seed, 0x5E45ull}), im_id);
      const Frame& frame = sframe.frame;
      t1 = NowMs();
      const double capture_ms = t1 - t0;
      if (k == 0) {
        const double p0 = NowMs();
        renderer.Render(simulator.EffectiveCamera(scene.cameras[k]), ropt);
        const double probe = NowMs() - p0;
        t_probe += probe;
        render_fraction = capture_ms > 0 ? std::min(1.0, probe / capture_ms) : 1.0;
        t1 = NowMs();
      }
      t_capture += capture_ms;
      t_render_est += capture_ms * render_fraction;
      frame_stats[slot].push_back(ComputeFrameStats(frame, seen, ClutterOptions{}));
      const double t2 = NowMs();
      t_stats += t2 - t1;
      sws[slot].AddSensorFrame(im_id, sframe, seen);
      t_write += NowMs() - t2;
      ++frames;
    }
    t0 = NowMs();
    for (std::size_t slot = 0; slot < slots.size(); ++slot) {
      SceneWriter& sw = sws[slot];
      SaveScene(scene, sw.PartialDir() / "scene.json");
      WriteJsonAtomic(sw.PartialDir() / "scene_stats.json",
                      SceneStatsJson(i, scene_seed, scene, frame_stats[slot],
                                     preset.target_visib ? &targeting : nullptr));
      sw.Finish();
    }
    t_write += NowMs() - t0;
    for (const SceneWriter& sw : sws) bytes += FolderBytes(sw.FinalDir());
    bar.Tick();
  }
  bar.Done();
  const double wall_s = (NowMs() - t_start - t_probe) / 1000.0;
  for (const std::string& split : splits) WriteAllTargets(writer, split);
  WriteDatasetStats(writer.Root(), splits, KnobsJson(preset));

  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  const double fps = wall_s > 0 ? frames / wall_s : 0;
  const double mbps = wall_s > 0 ? bytes / 1e6 / wall_s : 0;
  // Shares of the wall clock (probe excluded); "other" = progress, folder sizes, ...
  const double wall_ms = wall_s * 1000;
  const double t_sensor = t_capture - t_render_est;
  auto share = [&](double ms) { return wall_ms > 0 ? ms / wall_ms : 0.0; };
  const double t_other = std::max(0.0, wall_ms - (t_gen + t_physics + t_render_est + t_sensor + t_stats + t_write));
  const nlohmann::json timing = {
      {"preset", preset.name},
      {"frames", frames},
      {"wall_s", wall_s},
      {"frames_per_s", fps},
      {"mb_per_s", mbps},
      {"png_level", png_level},
      {"threads", threads},
      {"time_s", {{"layout", t_gen / 1000}, {"physics", t_physics / 1000}, {"render", t_render_est / 1000},
                  {"sensor", t_sensor / 1000}, {"stats", t_stats / 1000}, {"write", t_write / 1000},
                  {"other", t_other / 1000}}},
      {"share", {{"layout", share(t_gen)}, {"physics", share(t_physics)}, {"render", share(t_render_est)},
                 {"sensor", share(t_sensor)}, {"stats", share(t_stats)}, {"write", share(t_write)},
                 {"other", share(t_other)}}},
      {"probe_s", t_probe / 1000}};
  nlohmann::json summary = {
      {"dataset", writer.Root().string()},
      {"preset", preset.name},
      {"seed", seed},
      {"scenes_total", scenes},
      {"shard", std::to_string(shard.index) + "/" + std::to_string(shard.count)},
      {"scenes_written", todo.size()},
      {"scenes_skipped_complete", skipped},
      {"frames_written", frames},
      {"bytes_written", bytes},
      {"wall_s", wall_s},
      {"frames_per_s", fps},
      {"mb_per_s", mbps},
      {"time_s", timing["time_s"]},
      {"share", timing["share"]},
      {"warnings", warnings}};
  WriteJsonAtomic(writer.Root() / ("generate_" + std::to_string(shard.index) + "_of_" +
                                   std::to_string(shard.count) + ".json"),
                  summary);
  std::printf("%s: %zu scenes written, %d already complete, %ld frames in %.1f s "
              "(%.2f frames/s, %.1f MB/s)\n"
              "time: layout %.0f %%, physics %.0f %%, render %.0f %%, sensor model %.0f %%, "
              "stats %.0f %%, writing %.0f %%, other %.0f %% (render / sensor split by one "
              "exact re-render per scene)\n",
              writer.Root().c_str(), todo.size(), skipped, frames, wall_s, fps, mbps,
              100 * share(t_gen), 100 * share(t_physics), 100 * share(t_render_est),
              100 * share(t_sensor), 100 * share(t_stats), 100 * share(t_write), 100 * share(t_other));
  std::printf("%s\n", nlohmann::json{{"generate_timing", timing}}.dump().c_str());
  return 0;
}

}  // namespace testbed
