// testbed bench-speed's library (tools/loop/speed_bench.h): medians over runs, shares that
// add up, the ratio to raw Embree depth, datasets removed, strict options.
#include "tools/loop/speed_bench.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

double MedianOf(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

TEST(SpeedBench, MediansSharesAndRatioOnATinyPreset) {
  const fs::path dir = test::TempDir("speed_bench");
  SpeedBenchOptions o;
  o.cases = {{"tiny_test", ""}};  // the cameras' own sensor
  o.scenes = 1;
  o.runs = 3;
  o.raw_repeats = 2;
  o.threads = 2;
  o.work_dir = dir;
  int calls = 0;
  o.on_run = [&](std::size_t, int, const nlohmann::json&) { ++calls; };
  const nlohmann::json t = RunSpeedBench(o);
  EXPECT_EQ(calls, 3);
  ASSERT_EQ(t["cases"].size(), 1u);
  for (const nlohmann::json& c : t["cases"]) {
    ASSERT_EQ(c["runs"].size(), 3u);
    std::vector<double> fps, write;
    for (const nlohmann::json& r : c["runs"]) {
      EXPECT_GT(r["frames"].get<long>(), 0);
      fps.push_back(r["frames_per_s"].get<double>());
      write.push_back(r["share"]["write"].get<double>());
      double sum = 0;  // the parts of one run are disjoint slices of its wall clock
      for (const auto& [part, v] : r["share"].items()) {
        EXPECT_GE(v.get<double>(), 0.0) << part;
        sum += v.get<double>();
      }
      EXPECT_NEAR(sum, 1.0, 1e-6);
    }
    EXPECT_DOUBLE_EQ(c["frames_per_s"].get<double>(), MedianOf(fps));
    EXPECT_DOUBLE_EQ(c["share"]["write"].get<double>(), MedianOf(write));
    EXPECT_GT(c["raw_embree_depth_ms"].get<double>(), 0.0);
    EXPECT_NEAR(c["ratio_to_raw"].get<double>(),
                c["frame_ms"].get<double>() / c["raw_embree_depth_ms"].get<double>(), 1e-9);
    // A full frame (colour, GT, sensor, files) costs more than the bare ray cast.
    EXPECT_GT(c["ratio_to_raw"].get<double>(), 1.0);
  }
  EXPECT_TRUE(fs::is_empty(dir)) << "datasets left behind";
  fs::remove_all(dir);
}

TEST(SpeedBench, BadOptionsNameTheField) {
  SpeedBenchOptions o;
  o.work_dir = test::TempDir("speed_bench_bad", false);
  std::string error;
  o.runs = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("runs = 0"), std::string::npos) << error;
  o.runs = 1;
  o.png_level = 10;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("png_level"), std::string::npos) << error;
  EXPECT_THROW(RunSpeedBench(o), std::invalid_argument);
  o.png_level = 1;
  o.cases = {{"no_such_preset_xyz", ""}};
  EXPECT_THROW(RunSpeedBench(o), std::exception);
  EXPECT_FALSE(fs::exists(o.work_dir)) << "work started before the options were checked";
  EXPECT_EQ(DefaultSpeedCases().size(), 4u);
}

TEST(SpeedBench, CostGrowthPointsOnATinyPreset) {
  CostGrowthOptions o;
  o.preset = "tiny_test";
  o.instances = {20, 60};  // more than the preset's instances: every model is in both
  o.resolutions = {{64, 48}, {128, 96}};
  o.repeats = 1;
  o.threads = 2;
  const nlohmann::json g = RunCostGrowth(o);
  ASSERT_EQ(g["instances"].size(), 2u);
  EXPECT_EQ(g["instances"][1]["count"], 60);
  ASSERT_EQ(g["resolution"].size(), 2u);
  EXPECT_EQ(g["resolution"][1]["width"], 128);
  for (const char* key : {"instances", "resolution"}) {
    for (const nlohmann::json& p : g[key]) {
      EXPECT_GT(p["raw_ms"].get<double>(), 0.0);
      EXPECT_NEAR(p["ratio_to_raw"].get<double>(), p["render_ms"].get<double>() / p["raw_ms"].get<double>(), 1e-9);
    }
  }
  // Copies share the models: the unique triangles do not grow with the instances.
  EXPECT_EQ(g["instances"][0]["triangles"], g["instances"][1]["triangles"]);
  EXPECT_GT(g["instances"][0]["triangles"].get<std::size_t>(), 0u);
  o.repeats = 0;
  EXPECT_THROW(RunCostGrowth(o), std::invalid_argument);
}

}  // namespace
}  // namespace testbed
