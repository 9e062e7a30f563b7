// `testbed bench --preset shopfloor --detector sharework`: the closed loop writes scores
// (the paper's segmentation accuracy), a row in the experiment database and a report;
// and the paper's own items (shopfloor_items_small) with classification end to end.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::ReadJson;
using cli_test::Result;
using cli_test::RunTestbed;

// The issue's command on the shopfloor preset (2K, four cameras, 3 time steps): one
// scene, two background frames, segmentation only (classification has its own case).
TEST(ShareworkBenchCli, ShopfloorProducesScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("sharework_bench_cli");
  const fs::path params = root / "sharework.json";
  std::ofstream(params) << R"({"classify": false, "background_frames": 2})";
  const fs::path run = root / "runs" / "sharework";
  const Result r = RunTestbed("bench --preset shopfloor --detector sharework --scenes 1 --seed 3 --threads 2 --no-vsd --out " +
                              run.string() + " --params " + params.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json s = ReadJson(run / "SCORES.json");
  EXPECT_EQ(s.at("detector"), "sharework");
  ASSERT_TRUE(s.contains("segmentation_accuracy")) << s.dump();
  // Seed 3: 11 / 11 items segmented in the 12 images; nothing found scores 0.
  EXPECT_GE(s.at("segmentation_accuracy").get<double>(), 0.8) << s.dump();
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  EXPECT_EQ(s.at("detector_stats").at("detect").at("captures").get<int>(), 12);
  EXPECT_GT(s.at("detector_stats").at("cycle_time_4cams_s").get<double>(), 0);
  EXPECT_TRUE(fs::exists(run / "results.csv"));
  EXPECT_TRUE(fs::exists(run / "bench.json"));
  EXPECT_TRUE(fs::exists(root / "runs" / "experiments.sqlite"));
  EXPECT_NE(r.out.find("experiment database"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(run / "report" / "index.html")) << r.out;
  fs::remove_all(root);
}

// The paper's nine items at a quarter of 2K, classification trained on the pipeline's
// own segments (6 placements per item).
TEST(ShareworkBenchCli, PaperItemsSegmentedAndClassified) {
  const fs::path root = cli_test::MakeTempRoot("sharework_bench_items");
  const fs::path params = root / "sharework.json";
  std::ofstream(params) << R"({"background_frames": 3, "train_placements": 6, "train_cache": "none"})";
  const fs::path run = root / "runs" / "items";
  const Result r = RunTestbed("bench --preset shopfloor_items_small --detector sharework --scenes 2 --seed 5 --threads 2 "
                              "--no-vsd --out " + run.string() + " --params " + params.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json s = ReadJson(run / "SCORES.json");
  ASSERT_TRUE(s.contains("segmentation_accuracy")) << s.dump();
  ASSERT_TRUE(s.contains("classification_accuracy")) << s.dump();
  EXPECT_GE(s.at("segmentation_accuracy").get<double>(), 0.7) << s.dump();
  EXPECT_GE(s.at("classification_accuracy").get<double>(), 0.5) << s.dump();
  EXPECT_EQ(s.at("detector_stats").at("train").at("placements").get<int>(), 54);
  fs::remove_all(root);
}

}  // namespace
