// `testbed bench --preset tabletop_quarter_sphere --detector local-shape`: the closed loop
// writes scores (with the paper's recognition rate), a row in the experiment database and
// a report. One scene (11 views), spin images and few seeds keep it short.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

TEST(LocalShapeBenchCli, ProducesScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("local_shape_bench_cli");
  const fs::path params = root / "ls.json";
  std::ofstream(params) << R"({"descriptor": "si", "model_seeds": 150, "ransac_iterations": 300, "model_views": 10})";
  const fs::path run = root / "runs" / "local_shape";
  const Result r = RunTestbed("bench --preset tabletop_quarter_sphere --detector local-shape --scenes 1 --seed 3 --threads 2 --no-vsd --out " +
                              run.string() + " --params " + params.string());
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(fs::exists(run / "SCORES.json")) << r.out;
  const nlohmann::json s = cli_test::ReadJson(run / "SCORES.json");
  EXPECT_EQ(s.at("detector"), "local-shape");
  EXPECT_TRUE(s.contains("bop19_average_recall")) << s.dump();
  EXPECT_EQ(s.at("images").get<int>(), 11) << s.dump();
  // The pipeline ran on every view and its statistics reached the scores.
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  const nlohmann::json& det = s.at("detector_stats").at("detect");
  EXPECT_EQ(det.at("calls").get<int>(), 11) << det.dump();
  EXPECT_GT(det.at("mean_scene_seeds").get<double>(), 100) << det.dump();
  EXPECT_GT(det.at("mean_time_describe_s").get<double>(), 0) << det.dump();
  EXPECT_TRUE(fs::exists(run / "results.csv"));
  EXPECT_TRUE(fs::exists(run / "bench.json"));
  EXPECT_TRUE(fs::exists(root / "runs" / "experiments.sqlite"));
  EXPECT_NE(r.out.find("experiment database"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(run / "report" / "index.html"));
  fs::remove_all(root);
}

}  // namespace
