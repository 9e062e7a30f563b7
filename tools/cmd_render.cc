// testbed render --scene S.json --out DIR: one scene file, every camera of its rig
// (tools/loop/render_scene.h): flags, RenderSceneFile, one line per camera.
#include <cstdio>

#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/render_scene.h"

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

  RenderSceneOptions o;
  o.scene = scene_path;
  o.out = out_dir;
  o.sensor = sensor;
  o.preset = preset_name;
  o.repeat = repeat;
  o.normals = normals;
  o.threads = threads;
  const nlohmann::json summary = RenderSceneFile(o);
  for (const auto& c : summary["cameras"])
    std::printf("%s: %dx%d, %zu instances, %.2f ms median over %d (min %.2f, max %.2f)\n",
                c["name"].get<std::string>().c_str(), c["width"].get<int>(), c["height"].get<int>(),
                c["instances"].size(), c["timing_ms"]["median"].get<double>(),
                c["timing_ms"]["repeat"].get<int>(), c["timing_ms"]["min"].get<double>(),
                c["timing_ms"]["max"].get<double>());
  std::printf("wrote %s (BOP dataset, previews in preview/, summary in render.json)\n", o.out.c_str());
  return 0;
}

}  // namespace testbed
