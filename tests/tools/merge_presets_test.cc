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
#include <vector>
#include <algorithm>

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

// The shipped presets that generate (not scene files), by name.
std::vector<std::string> GeneratorPresets() {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(fs::path(TESTBED_SOURCE_DIR) / "assets" / "scenes")) {
    if (e.path().extension() != ".json") continue;
    if (ReadFile(e.path()).find("\"generator\"") == std::string::npos) continue;  // a scene file
    names.push_back(e.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Test size: images at most 320 px wide (intrinsics scaled with them), at most 4 frames
// per rig and one view per place. Every stage of generate still runs on every preset; only
// the pixel and frame counts fall (tools_video's 300 frames, the 2208 x 1242 shop floor).
void TrimToTestSize(nlohmann::json* j) {
  if (j->is_array()) {
    for (auto& v : *j) TrimToTestSize(&v);
    return;
  }
  if (!j->is_object()) return;
  const bool intrinsics = j->contains("width") && j->contains("height") && j->contains("fx") &&
                          j->contains("fy") && j->contains("cx") && j->contains("cy");
  if (intrinsics) {
    const int s = ((*j)["width"].get<int>() + 319) / 320;
    if (s > 1) {
      (*j)["width"] = (*j)["width"].get<int>() / s;
      (*j)["height"] = (*j)["height"].get<int>() / s;
      for (const char* k : {"fx", "fy"}) (*j)[k] = (*j)[k].get<double>() / s;
      for (const char* k : {"cx", "cy"}) (*j)[k] = ((*j)[k].get<double>() + 0.5) / s - 0.5;
    }
  }
  for (auto& [key, v] : j->items()) {
    if (key == "frames" && v.is_number_integer() && v.get<int>() > 4) {
      v = 4;
    } else if (key == "views_per_place" && v.is_number_integer()) {
      v = 1;
    } else {
      TrimToTestSize(&v);
    }
  }
}

class TestbedPresets : public ::testing::TestWithParam<std::string> {};

// One ctest test per preset, so ctest -j spreads them over the cores.
TEST_P(TestbedPresets, GeneratesOneSceneAndMergesBack) {
  const std::string name = GetParam();
  const fs::path d = fs::temp_directory_path() / ("testbed_presets_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  nlohmann::json preset =
      nlohmann::json::parse(ReadFile(fs::path(TESTBED_SOURCE_DIR) / "assets" / "scenes" / (name + ".json")));
  TrimToTestSize(&preset);
  const fs::path file = d / (name + ".json");
  std::ofstream(file) << preset.dump(1);
  const fs::path out = d / name;
  const Result r = RunTestbed("generate --preset " + file.string() + " --scenes 1 --seed 4 --out " + out.string());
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
  fs::remove_all(d);
}

INSTANTIATE_TEST_SUITE_P(Shipped, TestbedPresets, ::testing::ValuesIn(GeneratorPresets()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(TestbedPresetList, AtLeastFiveShipped) { EXPECT_GE(GeneratorPresets().size(), 5u); }

TEST(TestbedPhysicsPreset, DeterministicAcrossThreadCounts) {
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
