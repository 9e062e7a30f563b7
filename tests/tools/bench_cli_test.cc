// End-to-end tests of `testbed bench / detect / eval`: the closed loop with the zero-noise
// reference scores AR ~1, writes a database row and a report; the baseline gate exits 3
// on a drop; bad and empty results files are handled.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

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

// `--dataset DS --scenes N` scores the N scenes it ran, not every scene of DS (whose other
// images would count as misses).
TEST(BenchCli, ReusedDatasetScoresOnlyTheScenesItRan) {
  ASSERT_EQ(ZeroNoiseBench().code, 0) << ZeroNoiseBench().out;
  const Result r = RunTestbed("bench --preset tabletop_basic --detector gt-perturbed --dataset " +
                              (Root() / "run" / "dataset").string() + " --scenes 1 --threads 2 --no-vsd --no-report --out " +
                              (Root() / "one_scene").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json s = ReadJson(Root() / "one_scene" / "SCORES.json");
  EXPECT_EQ(s.at("images").get<int>(), 3);
  EXPECT_NEAR(s.at("bop19_average_recall").get<double>(), 1.0, 1e-6);
  EXPECT_NEAR(s.at("recall").get<double>(), 1.0, 1e-6);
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

// results.csv rows (scene_id, im_id, obj_id) -> the numbers of score, R and t (the time column left out).
std::map<std::string, std::vector<double>> ResultRows(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  std::map<std::string, std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (f.size() < 6) continue;
    std::vector<double> v;
    for (int k = 3; k < 6; ++k) {
      std::istringstream nums(f[k]);
      for (double d; nums >> d;) v.push_back(d);
    }
    rows[f[0] + "/" + f[1] + "/" + f[2]] = v;
  }
  return rows;
}

// The loop in memory and `detect` on the dataset it wrote hand the reference detector the
// same ground truth: on quarter-sphere views of 10 dropped objects (seed 3: 8 objects in 22
// views are visible, but under BOP's 10 % target floor) the same estimates come out, equal
// up to the written poses' rounding.
TEST(BenchCli, InMemoryLoopAndDetectOnTheWrittenDatasetGiveTheSameEstimates) {
  const fs::path root = Root() / "same_gt";
  const cli_test::BenchRun b = cli_test::RunBench(
      root, "loop", "--preset tabletop_quarter_sphere --detector gt-perturbed --scenes 2 --seed 3 --threads 2 --no-vsd",
      R"({"trans_noise_m": 0.005, "seed": 2})");
  ASSERT_EQ(b.result.code, 0) << b.result.out;
  const Result r = RunTestbed("detect --detector gt-perturbed --dataset " + (b.dir / "dataset").string() +
                              " --params " + (root / "loop.json").string() + " --out " + (root / "detect.csv").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto loop = ResultRows(b.dir / "results.csv"), detect = ResultRows(root / "detect.csv");
  EXPECT_GT(loop.size(), 100u);
  ASSERT_EQ(loop.size(), detect.size());
  for (const auto& [key, v] : loop) {
    ASSERT_TRUE(detect.count(key)) << key << " only in the in-memory loop's estimates";
    const std::vector<double>& w = detect.at(key);
    ASSERT_EQ(v.size(), w.size()) << key;
    for (std::size_t k = 0; k < v.size(); ++k) EXPECT_NEAR(v[k], w[k], 1e-6 * (1 + std::abs(v[k]))) << key << " value " << k;
  }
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
