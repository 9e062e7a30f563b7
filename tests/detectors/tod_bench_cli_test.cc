// `testbed bench --preset textured_groceries --detector tod`: the closed loop writes
// scores (with the paper's success rate), a row in the experiment database and a report.
// Few training views ("gt" poses through LearnViews) keep it short.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

TEST(TodBenchCli, ProducesScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("tod_bench_cli");
  // The closed loop on paper 003's validation set-up, small: 6 scenes, 24 training views
  // (the thesis uses 64 and reaches ~90 % here; 24 views gave 50-67 % on two seeds).
  const cli_test::BenchRun b =
      cli_test::RunBench(root, "tod", "--preset tod_validation --detector tod --scenes 6 --seed 5 --threads 2 --no-vsd",
                         R"({"poses": "gt", "views": 24})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  ASSERT_TRUE(cli_test::HasBenchFiles(b));
  const nlohmann::json& s = b.scores;
  EXPECT_EQ(s.at("detector"), "tod");
  ASSERT_TRUE(s.contains("success_rate")) << s.dump();
  // A broken pipeline (wrong poses, wrong objects, nothing found) scores 0 here.
  EXPECT_GE(s.at("success_rate").get<double>(), 0.3) << s.dump();
  EXPECT_GE(s.at("precision").get<double>(), 0.5) << s.dump();
  EXPECT_TRUE(s.contains("bop19_average_recall"));
  fs::remove_all(root);
}

// The issue's own command: `testbed bench --preset textured_groceries --detector tod`
// (3 scenes x 2 frames, "gt" training poses, 24 views; an explicit --db).
TEST(TodBenchCli, TexturedGroceriesProducesScoresDatabaseRowAndReport) {
  const fs::path root = fs::temp_directory_path() / ("tod_bench_cli_tg_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const fs::path params = root / "tod.json";
  std::ofstream(params) << R"({"poses": "gt", "views": 24})";
  const fs::path run = root / "runs" / "tod";
  const fs::path db = root / "db" / "experiments.sqlite";
  fs::create_directories(db.parent_path());
  const Result r = RunTestbed("bench --preset textured_groceries --detector tod --scenes 3 --seed 7 --threads 2 --no-vsd --out " +
                              run.string() + " --params " + params.string() + " --db " + db.string());
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(fs::exists(run / "SCORES.json")) << r.out;
  std::ifstream in(run / "SCORES.json");
  const nlohmann::json s = nlohmann::json::parse(in);
  EXPECT_EQ(s.at("detector"), "tod");
  ASSERT_TRUE(s.contains("success_rate")) << s.dump();
  // 6 images; 24 gt-posed views gave 4 successes with seed 7 (32 views: 3, 16: 1). A
  // broken pipeline finds nothing (0) or names absent objects.
  EXPECT_GE(s.at("success_rate").get<double>(), 0.3) << s.dump();
  EXPECT_GE(s.at("precision").get<double>(), 0.3) << s.dump();
  ASSERT_TRUE(s.contains("guess_stats")) << s.dump();
  EXPECT_EQ(s.at("guess_stats").at("confusions").get<int>(), 0) << s.dump();
  EXPECT_EQ(s.at("guess_stats").at("images").get<int>(), 6) << s.dump();
  // The detector's statistics reach the scores (query keypoints, feature-extraction time).
  ASSERT_TRUE(s.contains("detector_stats")) << s.dump();
  const nlohmann::json& rec = s.at("detector_stats").at("recognition");
  EXPECT_GT(rec.at("mean_query_features").get<double>(), 100) << rec.dump();
  EXPECT_GT(rec.at("mean_time_features_s").get<double>(), 0) << rec.dump();
  EXPECT_TRUE(fs::exists(run / "results.csv"));
  EXPECT_TRUE(fs::exists(run / "bench.json"));
  // The row in the database given by --db (and not in the default next to the run).
  ASSERT_TRUE(fs::exists(db)) << r.out;
  EXPECT_FALSE(fs::exists(root / "runs" / "experiments.sqlite"));
  const Result list = RunTestbed("runs list --db " + db.string());
  ASSERT_EQ(list.code, 0) << list.out;
  EXPECT_NE(list.out.find("textured_groceries"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("tod"), std::string::npos) << list.out;
  EXPECT_TRUE(fs::exists(run / "report" / "index.html"));
  fs::remove_all(root);
}

}  // namespace
