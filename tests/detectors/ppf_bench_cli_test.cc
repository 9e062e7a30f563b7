// `testbed bench --preset tabletop_basic` with the baselines (issue 16): ppf and linemod
// each give scores with their statistics, a row in the experiment database and a
// report. One scene (3 views); few reference points and training views keep it short.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

void ExpectBench(const std::string& detector, const std::string& params_json, const std::string& stat_key) {
  const fs::path root = cli_test::MakeTempRoot(detector + "_bench_cli");
  const cli_test::BenchRun b = cli_test::RunBench(
      root, detector, "--preset tabletop_basic --detector " + detector + " --scenes 1 --seed 2 --threads 2 --no-vsd",
      params_json, "TESTBED_CACHE=" + (root / "cache").string() + " ");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  ASSERT_TRUE(cli_test::HasBenchFiles(b));
  const nlohmann::json& s = b.scores;
  EXPECT_EQ(s.at("detector"), detector);
  ASSERT_TRUE(s.contains("bop19_average_recall")) << s.dump();
  EXPECT_EQ(s.at("images").get<int>(), 3) << s.dump();
  const nlohmann::json& det = s.at("detector_stats").at("detect");
  EXPECT_EQ(det.at("calls").get<int>(), 3) << det.dump();
  EXPECT_GT(det.at(stat_key).get<double>(), 0) << det.dump();
  fs::remove_all(root);
}

TEST(PpfBenchCli, ProducesScoresDatabaseRowAndReport) {
  ExpectBench("ppf", R"({"spread": false, "ref_step": 20, "icp_candidates": 1})", "mean_votes");
}

TEST(LinemodBenchCli, ProducesScoresDatabaseRowAndReport) {
  ExpectBench("linemod", R"({"views": 8})", "mean_time_match_s");
}

}  // namespace
