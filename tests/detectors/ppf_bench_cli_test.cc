// `testbed bench --preset tabletop_basic` with the baselines (issue 16): ppf and linemod
// each give scores with their statistics, a row in the experiment database and a
// report. One scene (3 views); linemod with few training views keeps it short.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

void ExpectBench(const std::string& detector, const std::string& params_json, const std::string& stat_key) {
  const fs::path root = cli_test::MakeTempRoot(detector + "_bench_cli");
  const fs::path params = root / "p.json";
  std::ofstream(params) << params_json;
  const fs::path run = root / "runs" / detector;
  const cli_test::Result r =
      cli_test::RunTestbed("bench --preset tabletop_basic --detector " + detector +
                               " --scenes 1 --seed 2 --threads 2 --no-vsd --out " + run.string() + " --params " +
                               params.string(),
                           "TESTBED_CACHE=" + (root / "cache").string() + " ");
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(fs::exists(run / "SCORES.json")) << r.out;
  const nlohmann::json s = cli_test::ReadJson(run / "SCORES.json");
  EXPECT_EQ(s.at("detector"), detector);
  ASSERT_TRUE(s.contains("bop19_average_recall")) << s.dump();
  EXPECT_EQ(s.at("images").get<int>(), 3) << s.dump();
  const nlohmann::json& det = s.at("detector_stats").at("detect");
  EXPECT_EQ(det.at("calls").get<int>(), 3) << det.dump();
  EXPECT_GT(det.at(stat_key).get<double>(), 0) << det.dump();
  EXPECT_TRUE(fs::exists(root / "runs" / "experiments.sqlite"));
  EXPECT_NE(r.out.find("experiment database"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(run / "report" / "index.html"));
  fs::remove_all(root);
}

TEST(PpfBenchCli, ProducesScoresDatabaseRowAndReport) {
  ExpectBench("ppf", R"({"spread": false})", "mean_votes");
}

TEST(LinemodBenchCli, ProducesScoresDatabaseRowAndReport) {
  ExpectBench("linemod", R"({"views": 30})", "mean_time_match_s");
}

}  // namespace
