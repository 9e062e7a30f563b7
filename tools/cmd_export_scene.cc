// testbed export-scene: one scene (a scene file, or a generated scene of a preset) as
// glTF 2.0 for Blender and other viewers (sim/scene_gltf.h): flags and printing only.
#include <cstdio>

#include "sim/scene_gltf.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/scene_choice.h"

namespace testbed {

int RunExportScene(int argc, char** argv) {
  CLI::App app{"Write one scene as glTF 2.0 (.gltf with embedded buffers, or .glb, by the "
               "extension of --out): instances with their meshes and PBR materials, the "
               "support plane and props, the scene's lights (KHR_lights_punctual) and its "
               "cameras. Either --scene FILE, or --preset P with --seed K --index I: the "
               "scene `testbed generate --preset P --seed K` writes as scene I.",
               "testbed export-scene"};
  std::string scene_path, preset_name, out;
  std::uint64_t seed = 0, material_seed = 0;
  int index = 0, camera = -1, threads = 0;
  auto* scene_opt = app.add_option("--scene", scene_path, "scene JSON file");
  auto* preset_opt = app.add_option("--preset", preset_name,
                                    "scene preset (name or file): generate the scene; with "
                                    "--scene: the preset that made it (its props)");
  auto* seed_opt = app.add_option("--seed", seed, "run seed of the generated scene")->check(SeedValue());
  auto* index_opt =
      app.add_option("--index", index, "scene index in that run")->check(CLI::Range(0, 100000000));
  app.add_option("--out", out, "output file, .gltf or .glb")->required();
  app.add_option("--camera", camera, "export only rig camera N (0-based; default: all)")
      ->check(CLI::Range(0, 100000));
  app.add_option("--material-seed", material_seed,
                 "photoreal material_seed: the metallic / roughness draw (default 0)")
      ->check(SeedValue());
  double resolution_scale = 1;
  app.add_option("--resolution-scale", resolution_scale,
                 "scale every camera's image (e.g. 0.5: 640x480 -> 320x240, same view)");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  if (!scene_opt->count() && !preset_opt->count())
    throw std::invalid_argument("give --scene FILE or --preset P (see --help)");
  if (scene_opt->count() && (seed_opt->count() || index_opt->count()))
    throw std::invalid_argument("--seed and --index generate a scene: not with --scene (see --help)");

  ModelLibrary lib = ModelLibrary::Default();
  Scene scene = ChosenScene(scene_opt->count() ? scene_path : "", preset_opt->count() ? preset_name : "",
                            seed, index, threads, &lib);
  if (resolution_scale != 1) ScaleCameras(&scene, resolution_scale);
  SceneGltfOptions o;
  o.camera = camera;
  o.photoreal.material_seed = material_seed;
  WriteSceneGltf(scene, lib, out, o);
  std::printf("%s: %zu instances, %zu cameras, %zu lights%s -> %s\n", scene.name.c_str(),
              scene.instances.size(), camera >= 0 ? std::size_t{1} : scene.cameras.size(),
              scene.lights.size(), scene.support.enabled ? ", support plane" : "", out.c_str());
  return 0;
}

}  // namespace testbed
