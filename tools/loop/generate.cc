// A BOP dataset of generated scenes (see generate.h).
#include "tools/loop/generate.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>

#include "core/random.h"
#include "models/model_library.h"
#include "scenes/props.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "tools/loop/dataset_files.h"
#include "tools/loop/run_identity.h"
#include "tools/loop/scene_capture.h"
#include "tools/loop/timing.h"
#include "tools/progress.h"

namespace testbed {
namespace {

// One output slot per sensor: split "test" and camera.json for a single camera; for a rig,
// split test_{name} and camera_{name}.json per sensor.
struct Slot {
  std::string split, camera_type;
  CameraSpec cam0;  // camera file: as the sensor preset renders it
};

std::vector<Slot> OutputSlots(const GenerateOptions& o) {
  const std::vector<RigSensorPreset>& rig_sensors = o.preset.camera.rig_sensors;
  std::vector<Slot> slots;
  const std::vector<CameraSpec> cams = RigCameras(o.preset.camera, 0, Eigen::Isometry3d::Identity());
  for (std::size_t k = 0; k < cams.size(); ++k) {
    Slot slot;
    slot.cam0 = cams[k];
    if (rig_sensors.empty()) {
      slot.split = "test";
      if (!o.sensor.empty()) slot.cam0.sensor = o.sensor;
    } else {
      slot.camera_type = rig_sensors[k].name;
      slot.split = "test_" + slot.camera_type;
    }
    slots.push_back(slot);
  }
  return slots;
}

// camera*.json of every slot and the models the scenes use (targets, distractors, props).
void WriteRootFiles(const GenerateOptions& o, const ModelLibrary& lib, const std::vector<Slot>& slots,
                    double depth_scale, BopWriter& writer) {
  for (const Slot& slot : slots) {
    writer.WriteCamera(ApplyPresetToCamera(slot.cam0, LoadSensorPreset(slot.cam0.sensor)).intrinsics,
                       depth_scale, slot.camera_type);
  }
  std::set<int> ids(o.preset.objects.begin(), o.preset.objects.end());
  ids.insert(o.preset.distractors.begin(), o.preset.distractors.end());
  for (int id : PropIds(o.preset)) ids.insert(id);
  writer.WriteModels(lib, std::vector<int>(ids.begin(), ids.end()));
}

// The scenes of this shard still to write (complete only when every split has them: else
// all are redone; the output is a pure function of the seed, so the rewritten splits come
// out identical).
std::vector<int> ScenesToDo(const GenerateOptions& o, const BopWriter& writer,
                            const std::vector<std::string>& splits, int* skipped) {
  std::vector<int> todo;
  *skipped = 0;
  for (int i = o.shard.index; i < o.scenes; i += o.shard.count) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", i);
    bool complete = true;
    for (const std::string& split : splits) {
      complete = complete && std::filesystem::exists(writer.Root() / split / name / "scene_gt.json");
    }
    if (complete) ++*skipped;
    else todo.push_back(i);
  }
  return todo;
}

// generate_timing: shares of the wall clock (probe excluded); "other" = progress, folder
// sizes, ... Capture is split into render and sensor model by one exact re-render of each
// scene's first camera.
nlohmann::json TimingJson(const GenerateOptions& o, const SceneCaptureTiming& t, const GenerateResult& r) {
  const double wall_ms = r.wall_s * 1000;
  const double t_sensor = t.capture_ms - t.render_est_ms;
  auto share = [&](double ms) { return wall_ms > 0 ? ms / wall_ms : 0.0; };
  const double t_other =
      std::max(0.0, wall_ms - (t.layout_ms + t.physics_ms + t.render_est_ms + t_sensor + t.stats_ms + t.write_ms));
  return {{"preset", o.preset.name},
          {"frames", r.frames},
          {"wall_s", r.wall_s},
          {"frames_per_s", r.frames_per_s},
          {"mb_per_s", r.mb_per_s},
          {"png_level", o.png_level},
          {"threads", o.threads},
          {"time_s", {{"layout", t.layout_ms / 1000}, {"physics", t.physics_ms / 1000},
                      {"render", t.render_est_ms / 1000}, {"sensor", t_sensor / 1000},
                      {"stats", t.stats_ms / 1000}, {"write", t.write_ms / 1000}, {"other", t_other / 1000}}},
          {"share", {{"layout", share(t.layout_ms)}, {"physics", share(t.physics_ms)},
                     {"render", share(t.render_est_ms)}, {"sensor", share(t_sensor)},
                     {"stats", share(t.stats_ms)}, {"write", share(t.write_ms)}, {"other", share(t_other)}}},
          {"probe_s", t.probe_ms / 1000}};
}

nlohmann::json SummaryJson(const GenerateOptions& o, const GenerateResult& r, std::uintmax_t bytes) {
  return {{"dataset", r.root.string()},
          {"preset", o.preset.name},
          {"seed", o.seed},
          {"scenes_total", o.scenes},
          {"shard", std::to_string(o.shard.index) + "/" + std::to_string(o.shard.count)},
          {"scenes_written", static_cast<std::size_t>(r.scenes_written)},
          {"scenes_skipped_complete", r.scenes_skipped},
          {"frames_written", r.frames},
          {"bytes_written", bytes},
          {"wall_s", r.wall_s},
          {"frames_per_s", r.frames_per_s},
          {"mb_per_s", r.mb_per_s},
          {"time_s", r.timing["time_s"]},
          {"share", r.timing["share"]},
          {"warnings", r.warnings}};
}

}  // namespace

bool GenerateOptions::IsValid(std::string* error) const {
  if (!preset.camera.rig_sensors.empty() && !sensor.empty()) {
    if (error) {
      *error = "--sensor: preset " + preset.name +
               " has a multi-sensor rig (camera.rig_sensors); each rig sensor names its own sensor model";
    }
    return false;
  }
  if (sensor.empty()) return true;
  try {
    LoadSensorPreset(sensor);
  } catch (const std::runtime_error& e) {
    if (error) *error = std::string("--sensor: ") + e.what();
    return false;
  }
  return true;
}

GenerateResult GenerateDataset(const GenerateOptions& o) {
  if (std::string error; !o.IsValid(&error)) throw std::invalid_argument(error);
  ClaimRunFolder(o.out, GenerateRunIdentity(o));  // before anything is written: refuse another run's folder
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(o.preset, &lib);  // bin walls, person, corridor, ... (non-target props)
  BopWriterOptions wopt;
  wopt.png_compression = o.png_level;
  wopt.dataset_name = o.preset.name;
  BopWriter writer(o.out, wopt);
  const std::vector<Slot> slots = OutputSlots(o);
  std::vector<std::string> splits;
  for (const Slot& slot : slots) splits.push_back(slot.split);
  WriteRootFiles(o, lib, slots, wopt.depth_scale, writer);
  GenerateResult r;
  r.root = writer.Root();
  const std::vector<int> todo = ScenesToDo(o, writer, splits, &r.scenes_skipped);

  Renderer renderer(lib);
  std::map<std::string, SensorPreset> sensors;  // by camera sensor name
  SceneCaptureOptions copt;
  copt.threads = o.threads;
  copt.splits = splits;
  copt.camera_sensor = o.sensor;
  copt.timing_probe = true;
  copt.sensor_model = [&](const std::string& name) -> const SensorPreset& {
    auto it = sensors.find(name);
    if (it == sensors.end()) it = sensors.emplace(name, LoadSensorPreset(name)).first;
    return it->second;
  };
  SceneCaptureTiming timing;
  std::uintmax_t bytes = 0;
  Progress bar("generate", o.progress ? static_cast<long>(todo.size()) : 0);
  const double t_start = NowMs();
  for (int i : todo) {
    const CapturedScene s = GenerateAndCaptureScene(o.preset, lib, renderer, writer, i,
                                                    SceneSeed(o.seed, static_cast<std::uint64_t>(i)), copt,
                                                    &timing, &r.warnings);
    for (const std::filesystem::path& dir : s.final_dirs) bytes += FolderBytes(dir);
    bar.Tick();
  }
  bar.Done();
  r.scenes_written = static_cast<int>(todo.size());
  r.frames = timing.frames;
  r.wall_s = (NowMs() - t_start - timing.probe_ms) / 1000.0;
  for (const std::string& split : splits) WriteAllTargets(writer, split);
  WriteDatasetStats(writer.Root(), splits, PresetKnobsJson(o.preset));
  r.frames_per_s = r.wall_s > 0 ? r.frames / r.wall_s : 0;
  r.mb_per_s = r.wall_s > 0 ? bytes / 1e6 / r.wall_s : 0;
  r.timing = TimingJson(o, timing, r);
  r.summary = SummaryJson(o, r, bytes);
  WriteJsonAtomic(writer.Root() / ("generate_" + std::to_string(o.shard.index) + "_of_" +
                                   std::to_string(o.shard.count) + ".json"),
                  r.summary);
  return r;
}

}  // namespace testbed
