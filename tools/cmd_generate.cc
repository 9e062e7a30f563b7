// testbed generate --preset P --scenes N --seed K --out DIR: a BOP dataset of generated
// scenes. Scene i uses SceneSeed(K, i), so any shard (--shard i/n takes the scenes with
// index % n == i) is produced alone. Finished scenes are skipped on a rerun; a scene
// interrupted half-way stays in a *.partial folder that readers ignore and is redone.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>

#include "models/model_library.h"
#include "models/random.h"
#include "scenes/generators.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/progress.h"
#include "tools/sensor_choice.h"
#include "tools/timing.h"

namespace testbed {
namespace {

struct Shard {
  int index = 0, count = 1;
};

Shard ParseShard(const std::string& s) {
  Shard sh;
  if (s.empty()) return sh;
  const auto slash = s.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t a = 0, b = 0;
    sh.index = std::stoi(s.substr(0, slash), &a);
    sh.count = std::stoi(s.substr(slash + 1), &b);
    if (a != slash || b != s.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument("--shard: expected i/n, got '" + s + "'");
  }
  if (sh.count < 1 || sh.index < 0 || sh.index >= sh.count)
    throw std::invalid_argument("--shard: need 0 <= i < n, got '" + s + "'");
  return sh;
}

std::uintmax_t FolderBytes(const std::filesystem::path& dir) {
  std::uintmax_t bytes = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) bytes += e.file_size();
  return bytes;
}

// test_targets_bop19.json over every complete scene on disk (instances with
// visib_fract >= 0.1, per image and object).
void WriteAllTargets(const BopWriter& writer, const std::string& split) {
  BopReader reader(writer.Root());
  std::vector<BopTarget> targets;
  for (int scene_id : reader.Scenes(split)) {
    const BopScene s = reader.LoadScene(split, scene_id);
    for (const auto& [im_id, image] : s.images) {
      std::map<int, int> counts;
      for (const BopGt& g : image.gts)
        if (g.visib_fract >= 0.1) ++counts[g.obj_id];
      for (const auto& [obj_id, n] : counts) targets.push_back({scene_id, im_id, obj_id, n});
    }
  }
  writer.WriteTargets(targets);
}

}  // namespace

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
  std::vector<CameraSpec> probe(1);
  ApplySensor(sensor, probe);  // validates the name before any work
  ModelLibrary lib = ModelLibrary::Default();

  BopWriterOptions wopt;
  wopt.png_compression = png_level;
  wopt.dataset_name = preset.name;
  BopWriter writer(out_dir, wopt);
  const std::string split = "test";
  writer.WriteCamera(preset.camera.intrinsics, wopt.depth_scale);
  std::set<int> ids(preset.objects.begin(), preset.objects.end());
  ids.insert(preset.distractors.begin(), preset.distractors.end());
  writer.WriteModels(lib, std::vector<int>(ids.begin(), ids.end()));

  std::vector<int> todo;
  int skipped = 0;
  for (int i = shard.index; i < scenes; i += shard.count) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", i);
    if (std::filesystem::exists(writer.Root() / split / name / "scene_gt.json")) ++skipped;
    else todo.push_back(i);
  }

  Renderer renderer(lib);
  RenderOptions ropt;
  ropt.threads = threads;
  double t_gen = 0, t_render = 0, t_write = 0;
  long frames = 0;
  std::uintmax_t bytes = 0;
  std::vector<std::string> warnings;
  Progress bar("generate", static_cast<long>(todo.size()));
  const double t_start = NowMs();
  for (int i : todo) {
    double t0 = NowMs();
    Scene scene = GenerateScene(preset, lib, SceneSeed(seed, static_cast<std::uint64_t>(i)), &warnings);
    ApplySensor(sensor, scene.cameras);
    renderer.SetScene(scene);
    double t1 = NowMs();
    t_gen += t1 - t0;
    SceneWriter sw = writer.BeginScene(split, i);
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      t0 = NowMs();
      const Frame frame = renderer.Render(scene.cameras[k], ropt);
      t1 = NowMs();
      sw.AddFrame(static_cast<int>(k), frame, scene);
      t_render += t1 - t0;
      t_write += NowMs() - t1;
      ++frames;
    }
    t0 = NowMs();
    SaveScene(scene, sw.PartialDir() / "scene.json");
    sw.Finish();
    t_write += NowMs() - t0;
    bytes += FolderBytes(sw.FinalDir());
    bar.Tick();
  }
  bar.Done();
  const double wall_s = (NowMs() - t_start) / 1000.0;
  WriteAllTargets(writer, split);

  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  const double fps = wall_s > 0 ? frames / wall_s : 0;
  const double mbps = wall_s > 0 ? bytes / 1e6 / wall_s : 0;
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
      {"time_s", {{"generate_and_bvh", t_gen / 1000}, {"render", t_render / 1000},
                  {"write", t_write / 1000}}},
      {"warnings", warnings}};
  WriteJsonAtomic(writer.Root() / ("generate_" + std::to_string(shard.index) + "_of_" +
                                   std::to_string(shard.count) + ".json"),
                  summary);
  std::printf("%s: %zu scenes written, %d already complete, %ld frames in %.1f s "
              "(%.1f frames/s, %.1f MB/s; render %.1f s, write %.1f s, layout %.1f s)\n",
              writer.Root().c_str(), todo.size(), skipped, frames, wall_s, fps, mbps,
              t_render / 1000, t_write / 1000, t_gen / 1000);
  return 0;
}

}  // namespace testbed
