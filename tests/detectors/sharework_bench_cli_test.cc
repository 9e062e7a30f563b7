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

// The issue's command on the shopfloor preset (2K, four cameras, 3 time steps): one
// scene, two background frames, segmentation only (classification has its own case).
TEST(ShareworkBenchCli, ShopfloorProducesScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("sharework_bench_cli");
  const cli_test::BenchRun b =
      cli_test::RunBench(root, "sharework", "--preset shopfloor --detector sharework --scenes 1 --seed 3 --threads 2 --no-vsd",
                         R"({"classify": false, "background_frames": 2})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  EXPECT_TRUE(cli_test::HasBenchFiles(b));
  const nlohmann::json& s = b.scores;
  EXPECT_EQ(s.at("detector"), "sharework");
  ASSERT_TRUE(s.contains("segmentation_accuracy")) << s.dump();
  // Seed 3: 11 / 11 items segmented in the 12 images; nothing found scores 0.
  EXPECT_GE(s.at("segmentation_accuracy").get<double>(), 0.8) << s.dump();
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  EXPECT_EQ(s.at("detector_stats").at("detect").at("captures").get<int>(), 12);
  EXPECT_GT(s.at("detector_stats").at("cycle_time_4cams_s").get<double>(), 0);
  fs::remove_all(root);
}

// The paper's nine items at a quarter of 2K, classification trained on the pipeline's
// own segments (6 placements per item).
TEST(ShareworkBenchCli, PaperItemsSegmentedAndClassified) {
  const fs::path root = cli_test::MakeTempRoot("sharework_bench_items");
  const cli_test::BenchRun b = cli_test::RunBench(
      root, "items", "--preset shopfloor_items_small --detector sharework --scenes 2 --seed 5 --threads 2 --no-vsd",
      R"({"background_frames": 3, "train_placements": 6, "train_cache": "none"})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  const nlohmann::json& s = b.scores;
  ASSERT_TRUE(s.contains("segmentation_accuracy")) << s.dump();
  ASSERT_TRUE(s.contains("classification_accuracy")) << s.dump();
  EXPECT_GE(s.at("segmentation_accuracy").get<double>(), 0.7) << s.dump();
  EXPECT_GE(s.at("classification_accuracy").get<double>(), 0.5) << s.dump();
  EXPECT_EQ(s.at("detector_stats").at("train").at("placements").get<int>(), 54);
  fs::remove_all(root);
}

}  // namespace
