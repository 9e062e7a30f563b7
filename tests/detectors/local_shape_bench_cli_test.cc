// `testbed bench --preset tabletop_quarter_sphere --detector local-shape`: the closed loop
// writes scores (with the paper's recognition rate), a row in the experiment database and
// a report. One scene (11 views), spin images and few seeds keep it short.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

TEST(LocalShapeBenchCli, ProducesScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("local_shape_bench_cli");
  const cli_test::BenchRun b = cli_test::RunBench(
      root, "local_shape", "--preset tabletop_quarter_sphere --detector local-shape --scenes 1 --seed 3 --threads 2 --no-vsd",
      R"({"descriptor": "si", "model_seeds": 150, "ransac_iterations": 300, "model_views": 10})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  ASSERT_TRUE(cli_test::HasBenchFiles(b));
  const nlohmann::json& s = b.scores;
  EXPECT_EQ(s.at("detector"), "local-shape");
  EXPECT_TRUE(s.contains("bop19_average_recall")) << s.dump();
  EXPECT_EQ(s.at("images").get<int>(), 11) << s.dump();
  // The pipeline ran on every view and its statistics reached the scores.
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  const nlohmann::json& det = s.at("detector_stats").at("detect");
  EXPECT_EQ(det.at("calls").get<int>(), 11) << det.dump();
  EXPECT_GT(det.at("mean_scene_seeds").get<double>(), 100) << det.dump();
  EXPECT_GT(det.at("mean_time_describe_s").get<double>(), 0) << det.dump();
  fs::remove_all(root);
}

}  // namespace
