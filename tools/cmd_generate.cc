// testbed generate --preset P --scenes N --seed K --out DIR: a BOP dataset of generated
// scenes (tools/loop/generate.h): flags, GenerateDataset, the summary lines.
#include <cstdio>

#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/generate.h"

namespace testbed {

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
  app.add_option("--seed", seed, "run seed; scene i uses SceneSeed(seed, i)")->check(SeedValue());
  app.add_option("--out", out_dir, "dataset folder")->required();
  app.add_option("--sensor", sensor, "sensor model for every camera (name or file)");
  app.add_option("--shard", shard_arg, "i/n: only scenes with index % n == i");
  app.add_option("--png-level", png_level, "PNG compression level 0-9")->check(CLI::Range(0, 9));
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  GenerateOptions o;
  o.shard = ParseShard(shard_arg);
  o.preset = FindPreset(preset_name);
  o.scenes = scenes;
  o.seed = seed;
  o.out = out_dir;
  o.sensor = sensor;
  o.png_level = png_level;
  o.threads = threads;
  const GenerateResult r = GenerateDataset(o);

  for (const auto& w : r.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  const nlohmann::json& share = r.timing["share"];
  auto pct = [&](const char* part) { return 100 * share[part].get<double>(); };
  std::printf("%s: %d scenes written, %d already complete, %ld frames in %.1f s "
              "(%.2f frames/s, %.1f MB/s)\n"
              "time: layout %.0f %%, physics %.0f %%, render %.0f %%, sensor model %.0f %%, "
              "stats %.0f %%, writing %.0f %%, other %.0f %% (render / sensor split by one "
              "exact re-render per scene)\n",
              r.root.c_str(), r.scenes_written, r.scenes_skipped, r.frames, r.wall_s, r.frames_per_s, r.mb_per_s,
              pct("layout"), pct("physics"), pct("render"), pct("sensor"), pct("stats"), pct("write"), pct("other"));
  std::printf("%s\n", nlohmann::json{{"generate_timing", r.timing}}.dump().c_str());
  return 0;
}

}  // namespace testbed
