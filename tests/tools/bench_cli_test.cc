// End-to-end tests of `testbed bench / detect / eval`: the closed loop with the zero-noise
// reference scores AR ~1, writes a database row and a report; the baseline gate exits 3
// on a drop; bad and empty results files are handled.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::Result;
using cli_test::ReadJson;
using cli_test::RunTestbed;


// One zero-noise bench run shared by the tests.
const fs::path& Root() {
  static const fs::path root = cli_test::MakeTempRoot("testbed_bench");
  return root;
}

const Result& ZeroNoiseBench() {
  static const Result r = RunTestbed("bench --preset tabletop_basic --detector gt-perturbed --scenes 2 --seed 1 --threads 2 --out " +
                                     (Root() / "run").string());
  return r;
}

TEST(BenchCli, ZeroNoiseClosedLoopScoresOneAndRecordsTheRun) {
  const Result& r = ZeroNoiseBench();
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("reference, not a pipeline"), std::string::npos) << r.out;
  const nlohmann::json s = ReadJson(Root() / "run" / "SCORES.json");
  EXPECT_NEAR(s.at("bop19_average_recall").get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(s.at("recall").get<double>(), 1.0, 1e-6);
  EXPECT_EQ(s.at("images").get<int>(), 6);
  EXPECT_TRUE(s.contains("detection_rate"));  // gt-perturbed gives boxes
  EXPECT_TRUE(s.at("breakdowns").contains("object"));
  const nlohmann::json b = ReadJson(Root() / "run" / "bench.json");
  EXPECT_EQ(b.at("detector"), "gt-perturbed");
  EXPECT_EQ(b.at("seed").get<int>(), 1);
  EXPECT_EQ(b.at("time_per_image_s").size(), 6u);
  EXPECT_NE(b.at("note").get<std::string>().find("reference, not a pipeline"), std::string::npos);
  EXPECT_TRUE(fs::exists(Root() / "run" / "dataset" / "test_targets_bop19.json"));
  EXPECT_TRUE(fs::exists(Root() / "experiments.sqlite"));
  EXPECT_NE(r.out.find("experiment database"), std::string::npos);
  EXPECT_TRUE(fs::exists(Root() / "run" / "report" / "index.html"));
}

TEST(BenchCli, RescoringTheWrittenDatasetGivesTheSameScores) {
  ASSERT_EQ(ZeroNoiseBench().code, 0);
  const Result r = RunTestbed("eval --dataset " + (Root() / "run" / "dataset").string() + " --results " +
                              (Root() / "run" / "results.csv").string() + " --out " +
                              (Root() / "rescored.json").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto a = ReadJson(Root() / "run" / "SCORES.json"), b = ReadJson(Root() / "rescored.json");
  for (const char* k : {"bop19_average_recall", "recall", "precision", "detection_rate", "guess_score"})
    EXPECT_EQ(a.at(k), b.at(k)) << k;
}

TEST(BenchCli, DetectThenEvalAndBaselineGateExits3OnADrop) {
  ASSERT_EQ(ZeroNoiseBench().code, 0);
  const fs::path params = Root() / "noisy.json";
  std::ofstream(params) << R"({"trans_noise_m": 0.02, "miss_rate": 0.3, "seed": 4})";
  const fs::path csv = Root() / "noisy" / "gtp_tabletop-test.csv";
  Result r = RunTestbed("detect --detector gt-perturbed --dataset " + (Root() / "run" / "dataset").string() +
                        " --params " + params.string() + " --out " + csv.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(csv));
  EXPECT_TRUE(fs::exists(Root() / "noisy" / "gtp_tabletop-test.json"));  // 2D boxes beside it
  r = RunTestbed("eval --no-vsd --dataset " + (Root() / "run" / "dataset").string() + " --results " + csv.string() +
                 " --out " + (Root() / "noisy" / "SCORES.json").string() + " --baseline " +
                 (Root() / "run" / "SCORES.json").string() + " --tolerance 0.02");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("regression: recall"), std::string::npos) << r.out;
  // Against itself: passes.
  r = RunTestbed("eval --dataset " + (Root() / "run" / "dataset").string() + " --results " +
                 (Root() / "run" / "results.csv").string() + " --out " + (Root() / "same.json").string() +
                 " --baseline " + (Root() / "run" / "SCORES.json").string());
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST(BenchCli, BadResultsFileNamesFileAndLine) {
  ASSERT_EQ(ZeroNoiseBench().code, 0);
  const fs::path bad = Root() / "bad.csv";
  std::ofstream(bad) << "scene_id,im_id,obj_id,score,R,t,time\n0,0,1,0.5,1 0 0 0 1 0 0 0 1,0 0 900,0.1\n"
                        "0,1,1,0.5,1 0 0 0 1 0 0 1,0 0 900,0.1\n";
  const Result r = RunTestbed("eval --dataset " + (Root() / "run" / "dataset").string() + " --results " +
                              bad.string() + " --out " + (Root() / "bad_scores.json").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("bad.csv:3"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(Root() / "bad_scores.json"));
}

TEST(BenchCli, EmptyResultsScoreZero) {
  ASSERT_EQ(ZeroNoiseBench().code, 0);
  for (const std::string& content : {std::string(""), std::string("scene_id,im_id,obj_id,score,R,t,time\n")}) {
    const fs::path empty = Root() / "empty.csv";
    std::ofstream(empty) << content;
    const fs::path out = Root() / "empty_scores.json";
    const Result r = RunTestbed("eval --no-vsd --dataset " + (Root() / "run" / "dataset").string() +
                                " --results " + empty.string() + " --out " + out.string());
    ASSERT_EQ(r.code, 0) << r.out;
    const auto s = ReadJson(out);
    EXPECT_EQ(s.at("bop19_average_recall").get<double>(), 0.0);
    EXPECT_EQ(s.at("recall").get<double>(), 0.0);
    EXPECT_FALSE(s.contains("time_per_image_s"));  // unknown, so absent
    EXPECT_FALSE(s.contains("detection_rate"));    // no 2D results
  }
}

TEST(BenchCli, BadParamsAndUnknownDetector) {
  const fs::path p = Root() / "badp.json";
  std::ofstream(p) << R"({"rot_noise": 1})";
  Result r = RunTestbed("bench --preset tabletop_basic --detector gt-perturbed --scenes 1 --params " + p.string() +
                        " --out " + (Root() / "x").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("rot_noise"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(Root() / "x"));
  r = RunTestbed("bench --preset tabletop_basic --detector warp --scenes 1 --out " + (Root() / "y").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("warp"), std::string::npos) << r.out;
  for (const char* c : {"bench", "detect", "eval"}) EXPECT_EQ(RunTestbed(std::string(c) + " --help").code, 0) << c;
}

}  // namespace
