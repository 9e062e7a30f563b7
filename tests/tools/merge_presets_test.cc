// Every scene preset in assets/scenes/ generates one scene through `testbed generate`
// (BOP dataset + scene_stats.json + stats.json), and merging that dataset alone gives it
// back unchanged; the physics preset is byte-identical across thread counts.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    if (rel.rfind("generate_", 0) == 0) continue;
    files[rel] = ReadFile(e.path());
  }
  return files;
}

}  // namespace

TEST(TestbedPresets, EveryPresetGeneratesOneSceneAndMergesBack) {
  const fs::path d = fs::temp_directory_path() / ("testbed_presets_" + std::to_string(getpid()));
  fs::remove_all(d);
  int presets = 0;
  for (const auto& e : fs::directory_iterator(fs::path(TESTBED_SOURCE_DIR) / "assets" / "scenes")) {
    if (e.path().extension() != ".json") continue;
    if (ReadFile(e.path()).find("\"generator\"") == std::string::npos) continue;  // a scene file
    const std::string name = e.path().stem().string();
    SCOPED_TRACE(name);
    ++presets;
    const fs::path out = d / name;
    const Result r = RunTestbed("generate --preset " + name + " --scenes 1 --seed 4 --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.out;
    // Split "test", or with a multi-sensor rig one split test_{sensor} per sensor (then
    // stats.json has {"knobs", "splits": {split: statistics}}).
    const nlohmann::json all = nlohmann::json::parse(ReadFile(out / "stats.json"));
    EXPECT_EQ(all.at("knobs").at("preset").get<std::string>(), name);
    const bool rig = all.contains("splits");
    std::map<std::string, nlohmann::json> split_stats;
    if (rig) {
      for (const auto& [split, st] : all.at("splits").items()) split_stats[split] = st;
    } else {
      split_stats["test"] = all;
    }
    EXPECT_EQ(rig, !fs::exists(out / "test"));
    for (const auto& [split, stats] : split_stats) {
      SCOPED_TRACE(split);
      EXPECT_TRUE(fs::exists(out / split / "000000" / "scene_gt.json"));
      EXPECT_TRUE(fs::exists(out / split / "000000" / "scene_stats.json"));
      EXPECT_EQ(stats.at("scenes").get<int>(), 1);
      EXPECT_GE(stats.at("images").get<int>(), 1);
      const double clutter = stats.at("clutter").at("mean").get<double>();
      EXPECT_GE(clutter, 0.0);
      EXPECT_LE(clutter, 1.0);
    }
    const Result m = RunTestbed("merge " + out.string() + " --out " + (d / (name + "_merged")).string());
    ASSERT_EQ(m.code, 0) << m.out;
    EXPECT_TRUE(Snapshot(out) == Snapshot(d / (name + "_merged")));
  }
  EXPECT_GE(presets, 5);
  fs::remove_all(d);
}

TEST(TestbedPresets, PhysicsPresetIsDeterministicAcrossThreadCounts) {
  const fs::path d = fs::temp_directory_path() / ("testbed_presets_det_" + std::to_string(getpid()));
  fs::remove_all(d);
  const std::string common = "generate --preset tabletop_quarter_sphere --scenes 2 --seed 9 --out ";
  ASSERT_EQ(RunTestbed(common + (d / "t1").string() + " --threads 1").code, 0);
  ASSERT_EQ(RunTestbed(common + (d / "t2").string() + " --threads 2").code, 0);
  const auto a = Snapshot(d / "t1"), b = Snapshot(d / "t2");
  ASSERT_GT(a.size(), 20u);
  EXPECT_TRUE(a == b);
  fs::remove_all(d);
}
