// `testbed bench --detector rfch | rococo | rococo3d` on paper 001's rococo_objects set-up,
// shortened (4 targets and 1 control, 2 frames per scene, 1 training view per object, a coarser window grid): scores with 2D detection
// measures, detector statistics, a database row and a report for each of the three.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include "core/asset_paths.h"
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

TEST(RococoBenchCli, EachModeProducesBoxScoresDatabaseRowAndReport) {
  const fs::path root = cli_test::MakeTempRoot("rococo_bench_cli");
  // The shipped preset with a 2-frame trajectory.
  nlohmann::json preset = nlohmann::json::parse(std::ifstream(testbed::AssetsDir() / "scenes" / "rococo_objects.json"));
  preset["name"] = "rococo_objects_short";
  preset["rig"]["frames"] = 2;
  preset["rig"]["keyframes"] = 2;
  // 4 of the 11 targets (the red boxes 2 / 101 and the red cans 5 / 103) and one control:
  // the same stages on a third of the training and search work.
  preset["objects"] = {2, 5, 101, 103};
  preset["num_objects"] = {{"min", 2}, {"max", 4}};
  preset["distractors"] = {105};
  preset["num_distractors"] = {{"min", 1}, {"max", 1}};
  std::ofstream(root / "preset.json") << preset.dump();
  std::ofstream(root / "params.json") << R"({"training_views": 1, "stride_px": 8})";
  for (const std::string name : {"rfch", "rococo", "rococo3d"}) {
    const fs::path run = root / "runs" / name;
    const Result r = RunTestbed("bench --preset " + (root / "preset.json").string() + " --detector " + name +
                                " --scenes 1 --seed 4 --threads 2 --no-vsd --out " + run.string() + " --params " +
                                (root / "params.json").string());
    ASSERT_EQ(r.code, 0) << r.out;
    const nlohmann::json s = cli_test::ReadJson(run / "SCORES.json");
    EXPECT_EQ(s.at("detector"), name);
    ASSERT_TRUE(s.contains("detection_rate")) << s.dump();  // 2D boxes reached the scores
    ASSERT_TRUE(s.contains("fppi")) << s.dump();
    EXPECT_EQ(s.at("detector_stats").at("training").at("objects").get<int>(), 4) << s.dump();
    EXPECT_GT(s.at("detector_stats").at("query").at("mean_hypotheses").get<double>(), 0) << s.dump();
    EXPECT_TRUE(fs::exists(run / "report" / "index.html"));
  }
  EXPECT_TRUE(fs::exists(root / "runs" / "experiments.sqlite"));
  fs::remove_all(root);
}

}  // namespace
