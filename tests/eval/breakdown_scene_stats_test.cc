// Breakdowns by clutter and by generator knobs from the per-scene scene_stats.json that
// `testbed generate` really writes (SPLIT/{scene:06d}/scene_stats.json): generate a small
// tools_textureless dataset with the testbed binary, score gt-perturbed results with
// `testbed eval`, and check breakdowns.clutter / breakdowns.knobs against the files.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/test_paths.h"

namespace {

namespace fs = std::filesystem;

std::pair<int, std::string> RunTestbed(const std::string& args) {
  const std::string cmd = std::string(TESTBED_BIN_DIR) + "/testbed " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {-1, "popen failed"};
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), p)) out += buf;
  const int st = pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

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

TEST(BreakdownSceneStats, ClutterAndKnobsFromGeneratedDataset) {
  if (!fs::exists(fs::path(TESTBED_BIN_DIR) / "testbed")) GTEST_SKIP() << "testbed binary not built";
  const fs::path dir = fs::temp_directory_path() / ("breakdown_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const fs::path data = dir / "data";
  auto r = RunTestbed("generate --preset tools_textureless --scenes 3 --seed 11 --threads 1 --out " + data.string());
  ASSERT_EQ(r.first, 0) << r.second;
  const std::string params = std::string(TESTBED_SOURCE_DIR) + "/assets/detectors/gt_perturbed_noisy.json";
  r = RunTestbed("detect --detector gt-perturbed --params " + params + " --dataset " + data.string() +
          " --out " + (dir / "r.csv").string());
  ASSERT_EQ(r.first, 0) << r.second;
  r = RunTestbed("eval --no-vsd --dataset " + data.string() + " --results " + (dir / "r.csv").string() +
          " --out " + (dir / "SCORES.json").string());
  ASSERT_EQ(r.first, 0) << r.second;
  const nlohmann::json s = ReadJson(dir / "SCORES.json");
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
