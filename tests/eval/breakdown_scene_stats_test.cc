// Breakdowns by clutter and by generator knobs from the per-scene scene_stats.json that
// generated datasets carry (SPLIT/{scene:06d}/scene_stats.json, written by sim's
// WriteSceneStats): a small tools_textureless dataset built here through the simulator
// (generated scenes, sensed frames, frame statistics), results that find two thirds of
// the targets exactly, scored by eval; breakdowns.clutter / breakdowns.knobs checked
// against the files. No testbed binary.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "core/random.h"
#include "eval/bop_scoring.h"
#include "eval/measures.h"
#include "eval/results_io.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/props.h"
#include "sim/bop_dataset.h"
#include "sim/occlusion_targeting.h"
#include "sim/renderer.h"
#include "sim/scene_stats.h"
#include "sim/sensor.h"
#include "tests/test_util.h"

namespace {

namespace fs = std::filesystem;
using namespace testbed;

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  nlohmann::json j;
  in >> j;
  return j;
}

std::string ClutterLabel(double c) {
  const int b = static_cast<int>(c * 10);
  if (c >= 0.7) return ">70 %";
  return std::to_string(b * 10) + "-" + std::to_string(b * 10 + 10) + " %";
}

// `scenes` scenes of the preset into a BOP dataset at `root` (split test, scene_stats.json
// per scene, targets file: target instances with visib_fract >= 0.1); the exact poses of
// two of every three visible targets as results.
std::vector<PoseEstimate> WriteDataset(const ScenePreset& preset, int scenes, std::uint64_t seed, const fs::path& root) {
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  BopWriter writer(root);
  std::set<int> ids(preset.objects.begin(), preset.objects.end());
  ids.insert(preset.distractors.begin(), preset.distractors.end());
  for (int id : PropIds(preset)) ids.insert(id);
  writer.WriteModels(lib, std::vector<int>(ids.begin(), ids.end()));
  const std::vector<CameraSpec> cams = RigCameras(preset.camera, 0, Eigen::Isometry3d::Identity());
  writer.WriteCamera(ApplyPresetToCamera(cams[0], LoadSensorPreset(cams[0].sensor)).intrinsics,
                     writer.Options().depth_scale);
  Renderer renderer(lib);
  std::vector<BopTarget> targets;
  std::vector<PoseEstimate> estimates;
  int n = 0;
  for (int i = 0; i < scenes; ++i) {
    const std::uint64_t scene_seed = SceneSeed(seed, static_cast<std::uint64_t>(i));
    OcclusionTargetingResult targeting;
    Scene scene;
    if (preset.target_visib) {
      OcclusionTargetingOptions topt;
      topt.visib_fract = preset.visib_fract;
      topt.attempts = preset.visib_attempts;
      targeting = GenerateWithOcclusion(preset, lib, renderer, scene_seed, topt, nullptr);
      scene = targeting.scene;
    } else {
      scene = GenerateScene(preset, lib, scene_seed, nullptr);
    }
    renderer.SetScene(scene);
    SceneWriter sw = writer.BeginScene("test", i);
    std::vector<FrameStats> frames;
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      const SensorFrame f = SensorSimulator(renderer, LoadSensorPreset(scene.cameras[k].sensor))
                                .Capture(scene.cameras[k], RenderOptions{}, HashKey({scene_seed, 0x5E45ull}),
                                         static_cast<int>(k));
      frames.push_back(ComputeFrameStats(f.frame, scene, ClutterOptions{}));
      sw.AddSensorFrame(static_cast<int>(k), f, scene);
      std::map<int, int> counts;
      for (const InstanceGt& g : f.frame.gt.instances) {
        if (!g.is_target || g.visib_fract < 0.1) continue;
        ++counts[g.obj_id];
        if (n++ % 3 == 2) continue;
        PoseEstimate e;
        e.scene_id = i;
        e.im_id = static_cast<int>(k);
        e.obj_id = g.obj_id;
        e.score = 1;
        e.cam_from_obj = g.cam_from_obj;
        estimates.push_back(e);
      }
      for (const auto& [obj_id, c] : counts) targets.push_back({i, static_cast<int>(k), obj_id, c});
    }
    SceneStatsInput stats;
    stats.scene_id = i;
    stats.scene_seed = scene_seed;
    stats.scene = &scene;
    stats.frames = &frames;
    stats.targeting = preset.target_visib ? &targeting : nullptr;
    WriteSceneStats(sw.PartialDir() / "scene_stats.json", stats);
    sw.Finish();
  }
  writer.WriteTargets(targets);
  return estimates;
}

TEST(BreakdownSceneStats, ClutterAndKnobsFromGeneratedDataset) {
  const fs::path dir = test::TempDir("breakdown");
  const fs::path data = dir / "data";
  const std::vector<PoseEstimate> estimates = WriteDataset(FindPreset("tools_textureless"), 3, 11, data);
  ASSERT_FALSE(estimates.empty());
  BopReader reader(data);
  Bop19Options bopt;
  bopt.compute_vsd = false;
  const Bop19Scores bop = ScoreBop19(reader, "test", estimates, bopt);
  const MeasureScores m = ComputeMeasures(reader, "test", estimates, nullptr, MeasureOptions{});
  const nlohmann::json s = nlohmann::json::parse(FormatScoresJson(bop, m));
  const int valid = s.at("counts").at("valid_gts").get<int>();
  ASSERT_GT(valid, 0);

  // Expected per clutter bin and per support texture: valid GTs (inst_count of the targets
  // file) of the images in it, from the scene_stats.json files themselves.
  std::map<std::pair<int, int>, int> inst;
  for (const auto& t : ReadJson(data / "test_targets_bop19.json"))
    inst[{t.at("scene_id").get<int>(), t.at("im_id").get<int>()}] += t.at("inst_count").get<int>();
  std::map<std::string, int> want_clutter, want_texture, want_objects;
  int scenes_with_stats = 0;
  for (const auto& e : fs::directory_iterator(data / "test")) {
    const fs::path f = e.path() / "scene_stats.json";
    if (!fs::exists(f)) continue;
    ++scenes_with_stats;
    const nlohmann::json st = ReadJson(f);
    const int scene_id = st.at("scene_id").get<int>();
    for (const auto& fr : st.at("frames")) {
      ASSERT_TRUE(fr.contains("clutter")) << f;  // tools_textureless renders colour
      const int n = inst[{scene_id, fr.at("im_id").get<int>()}];
      want_clutter[ClutterLabel(fr.at("clutter").get<double>())] += n;
      want_texture[st.at("knobs").at("support_texture").get<std::string>()] += n;
      want_objects[std::to_string(st.at("objects").get<int>())] += n;
    }
  }
  ASSERT_EQ(scenes_with_stats, 3);

  const nlohmann::json& b = s.at("breakdowns");
  ASSERT_TRUE(b.contains("clutter")) << b.dump(1);
  int sum = 0;
  std::map<std::string, int> got_clutter;
  for (auto it = b["clutter"].begin(); it != b["clutter"].end(); ++it) {
    got_clutter[it.key()] = it.value().at("gts").get<int>();
    sum += it.value().at("gts").get<int>();
    EXPECT_LE(it.value().at("correct").get<int>(), it.value().at("gts").get<int>());
  }
  EXPECT_EQ(sum, valid);
  EXPECT_EQ(got_clutter, want_clutter);

  ASSERT_TRUE(b.contains("knobs")) << b.dump(1);
  const nlohmann::json& k = b["knobs"];
  for (const char* name : {"support_texture", "objects", "distractors", "ambient",
                           "background_mean", "lights_count", "camera_elevation_deg"}) {
    ASSERT_TRUE(k.contains(name)) << name << " in " << k.dump(1);
    int ksum = 0;
    for (auto it = k[name].begin(); it != k[name].end(); ++it) ksum += it.value().at("gts").get<int>();
    EXPECT_EQ(ksum, valid) << name;
  }
  std::map<std::string, int> got_texture, got_objects;
  for (auto it = k["support_texture"].begin(); it != k["support_texture"].end(); ++it)
    got_texture[it.key()] = it.value().at("gts").get<int>();
  for (auto it = k["objects"].begin(); it != k["objects"].end(); ++it)
    got_objects[it.key()] = it.value().at("gts").get<int>();
  EXPECT_EQ(got_texture, want_texture);
  EXPECT_EQ(got_objects, want_objects);
  fs::remove_all(dir);
}

}  // namespace
