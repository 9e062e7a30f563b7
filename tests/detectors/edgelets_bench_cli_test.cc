// `testbed bench --preset tools_textureless --detector edgelets`: the closed loop writes
// scores (detection rate / FPPI from the 2D boxes, the detector's statistics), a row in the
// experiment database and a report; bad parameters are one-line errors. Few training
// views and random paths keep it short.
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

TEST(EdgeletsBenchCli, ToolsTexturelessProducesScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("edgelets_bench_cli");
  const cli_test::BenchRun b =
      cli_test::RunBench(root, "edgelets", "--preset tools_textureless --detector edgelets --scenes 4 --seed 5 --threads 2 --no-vsd",
                         R"({"views": 10, "random_paths": 30, "time_budget_ms": 300, "budget_clock": "work"})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  EXPECT_TRUE(cli_test::HasBenchFiles(b));
  const nlohmann::json& s = b.scores;
  EXPECT_EQ(s.at("detector"), "edgelets");
  ASSERT_TRUE(s.contains("detection_rate")) << s.dump();
  ASSERT_TRUE(s.contains("fppi")) << s.dump();
  // A broken pipeline finds nothing (0) here; 10 views per object found 3 of 9 with seed 5.
  EXPECT_GT(s.at("detection_rate").get<double>(), 0.0) << s.dump();
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  EXPECT_EQ(s.at("detector_stats").at("detection").at("images").get<int>(), 4);
  EXPECT_EQ(s.at("detector_stats").at("training").at("views").get<int>(), 100);
  EXPECT_GT(s.at("detector_stats").at("training").at("library_entries").get<double>(), 0);
  fs::remove_all(root);
}

TEST(EdgeletsBenchCli, BadParametersAreOneLineErrors) {
  const fs::path root = fs::temp_directory_path() / ("edgelets_bench_bad_" + std::to_string(::getpid()));
  fs::create_directories(root);
  const fs::path params = root / "bad.json";
  std::ofstream(params) << R"({"alpha": -2})";
  const Result r = RunTestbed("bench --preset tools_textureless --detector edgelets --scenes 1 --seed 1 --no-vsd --out " +
                              (root / "run").string() + " --params " + params.string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("'alpha'"), std::string::npos) << r.out;
  EXPECT_LE(cli_test::LineCount(r.out), 1u) << r.out;
  fs::remove_all(root);
}

}  // namespace
