// End-to-end tests of `testbed experiment`: arms x runs of the closed loop pooled per arm
// (the pooled mean equals the mean of the run folders' SCORES.json), arms of one run share
// one dataset (the same images), repeat "detector_seed" keeps the images and varies the
// detector's seed, a rerun keeps finished runs, a bad file fails up front on one line,
// the report page is written, and every shipped experiment file parses (--list).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::Result;
using cli_test::ReadJson;
using cli_test::RunTestbed;


const fs::path& Root() {
  static const fs::path root = cli_test::MakeTempRoot("testbed_experiment");
  return root;
}

fs::path WriteFile(const std::string& name, const std::string& text) {
  const fs::path p = Root() / name;
  std::ofstream(p) << text;
  return p;
}

// Two noise levels of the gt-perturbed reference on tiny_test.
std::string NoiseExperiment(const std::string& repeat, int runs) {
  return R"({"name": "noise", "title": "noise", "paper": "test", "preset": "tiny_test", "detector": "gt-perturbed",
  "params": {"rot_noise_deg": 1, "seed": 3}, "scenes": 6, "seed": 11, "runs": )" +
         std::to_string(runs) + R"(, "repeat": ")" + repeat + R"(",
  "columns": [{"key": "recall", "format": "percent"}, {"key": "counts.estimates", "format": "count"}],
  "arms": [{"id": "low", "params": {"trans_noise_m": 0.001}},
           {"id": "high", "params": {"trans_noise_m": 0.02}}],
  "ratios": [{"key": "recall", "numerator": "high", "denominator": "low"}]})";
}

TEST(ExperimentCli, PoolsRunsSharesDatasetsAndResumes) {
  const fs::path file = WriteFile("noise.json", NoiseExperiment("scenes", 3));
  const fs::path out = Root() / "noise";
  const Result r = RunTestbed("experiment " + file.string() + " --out " + out.string() + " --threads 2");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json x = ReadJson(out / "experiment.json");
  ASSERT_EQ(x["arms"].size(), 2u);
  for (const auto& arm : x["arms"]) {
    double sum = 0;
    for (int k = 0; k < 3; ++k) {
      const fs::path run = out / arm["id"].get<std::string>() / ("run_0" + std::to_string(k));
      const nlohmann::json s = ReadJson(run / "SCORES.json");
      sum += s["recall"].get<double>();
      const nlohmann::json b = ReadJson(run / "bench.json");
      EXPECT_EQ(b["kind"], "experiment");
      EXPECT_EQ(b["seed"].get<int>(), 11 + k);  // repeat scenes: seed + k
      // Both arms of run k see the dataset the first arm generated.
      EXPECT_EQ(fs::path(b["dataset"].get<std::string>()).lexically_normal(),
                fs::absolute(out / "low" / ("run_0" + std::to_string(k)) / "dataset").lexically_normal());
      EXPECT_EQ(b["reused_dataset"].get<bool>(), arm["id"] == "high");
    }
    EXPECT_NEAR(arm["stats"]["recall"]["mean"].get<double>(), sum / 3, 1e-12);
    EXPECT_EQ(arm["stats"]["recall"]["n"].get<int>(), 3);
  }
  const double low = x["arms"][0]["stats"]["recall"]["mean"].get<double>();
  const double high = x["arms"][1]["stats"]["recall"]["mean"].get<double>();
  EXPECT_GT(low, 0.95);  // 1 mm / 1 deg: every pose within 0.1 d
  EXPECT_LT(high, 0.6);  // 2 cm of noise on objects of ~7-10 cm
  EXPECT_NEAR(x["ratios"][0]["value"].get<double>(), high / low, 1e-12);
  EXPECT_TRUE(fs::is_regular_file(out / "report" / "index.html"));
  EXPECT_TRUE(fs::is_regular_file(out / "low" / "run_00" / "report" / "index.html"));
  EXPECT_NE(r.out.find("high / low"), std::string::npos) << r.out;

  // A rerun keeps every finished run (nothing regenerated) and gives the same table.
  const auto mtime = fs::last_write_time(out / "high" / "run_01" / "SCORES.json");
  const Result again = RunTestbed("experiment " + file.string() + " --out " + out.string() + " --no-report");
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_EQ(fs::last_write_time(out / "high" / "run_01" / "SCORES.json"), mtime);
  EXPECT_EQ(ReadJson(out / "experiment.json")["arms"], x["arms"]);
}

TEST(ExperimentCli, DetectorSeedRepeatKeepsTheImages) {
  const fs::path file = WriteFile("seeded.json", NoiseExperiment("detector_seed", 2));
  const fs::path out = Root() / "seeded";
  const Result r = RunTestbed("experiment " + file.string() + " --out " + out.string() + " --no-report");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* arm : {"low", "high"}) {
    const nlohmann::json b0 = ReadJson(out / arm / "run_00" / "bench.json");
    const nlohmann::json b1 = ReadJson(out / arm / "run_01" / "bench.json");
    EXPECT_EQ(b0["seed"], b1["seed"]);
    EXPECT_EQ(b0["params"]["seed"].get<int>() + 1, b1["params"]["seed"].get<int>());
    EXPECT_EQ(b1["dataset"], ReadJson(out / "low" / "run_00" / "bench.json")["dataset"]);
  }
  // Other detector seeds, other noise draws: the high-noise runs differ somewhere.
  const std::string e0 = ReadJson(out / "high" / "run_00" / "SCORES.json").dump();
  const std::string e1 = ReadJson(out / "high" / "run_01" / "SCORES.json").dump();
  EXPECT_NE(e0, e1);
}

// An arm's own seed: its runs use it (seed + k), so two arms of the same preset see other
// scenes (no shared dataset); an arm without one keeps the experiment's.
TEST(ExperimentCli, ArmSeedGivesTheArmItsOwnScenes) {
  const fs::path file = WriteFile("arm_seed.json", R"({"name": "arm_seed", "preset": "tiny_test",
  "detector": "gt-perturbed", "params": {"rot_noise_deg": 1, "seed": 3}, "scenes": 2, "seed": 11, "runs": 2,
  "columns": [{"key": "recall", "format": "percent"}],
  "arms": [{"id": "a"}, {"id": "b", "seed": 500}, {"id": "c"}]})");
  const fs::path out = Root() / "arm_seed";
  const Result r = RunTestbed("experiment " + file.string() + " --out " + out.string() + " --no-report");
  ASSERT_EQ(r.code, 0) << r.out;
  for (int k = 0; k < 2; ++k) {
    const std::string run = "run_0" + std::to_string(k);
    const nlohmann::json a = ReadJson(out / "a" / run / "bench.json");
    const nlohmann::json b = ReadJson(out / "b" / run / "bench.json");
    const nlohmann::json c = ReadJson(out / "c" / run / "bench.json");
    EXPECT_EQ(a["seed"].get<int>(), 11 + k);
    EXPECT_EQ(b["seed"].get<int>(), 500 + k);
    EXPECT_FALSE(b["reused_dataset"].get<bool>());
    EXPECT_TRUE(c["reused_dataset"].get<bool>());  // same preset and seed as a
    EXPECT_EQ(c["dataset"], a["dataset"]);
    const std::string scene = "dataset/test/000000/scene_gt.json";
    std::ifstream fa(out / "a" / run / scene), fb(out / "b" / run / scene);
    const std::string ta((std::istreambuf_iterator<char>(fa)), {}), tb((std::istreambuf_iterator<char>(fb)), {});
    ASSERT_FALSE(ta.empty());
    EXPECT_NE(ta, tb) << "arm b must see other scenes";
  }
  EXPECT_EQ(ReadJson(out / "experiment.json")["arms"][1]["seed"].get<int>(), 500);
}

// The parser's rules are unit tests (tests/loop/experiment_parse_test.cc); here the
// command: a bad file exits 2 with one line "FILE: /json/path: ..." before any work.
TEST(ExperimentCli, BadFileFailsUpFrontOnOneLine) {
  const fs::path file = WriteFile("bad.json", R"({"name": "x", "preset": "tiny_test", "detector": "gt-perturbed",
      "columns": [{"key": "recall"}], "arms": [{"id": "a"}], "runz": 3})");
  const fs::path out = Root() / "bad";
  const Result r = RunTestbed("experiment " + file.string() + " --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("testbed experiment: error: " + file.string() + ": /runz: unknown key"), std::string::npos)
      << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(out)) << "nothing is written before the file is valid";
}

TEST(ExperimentCli, ShippedExperimentsParse) {
  const Result r = RunTestbed("experiment --list");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* name : {"tod_validation", "tod_lsh_vs_bf", "tod_orb_vs_sift", "tod_duplicates",
                           "tod_distractors", "tod_lookalike", "tod_ycb"}) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name << " missing from\n" << r.out;
  }
}

}  // namespace
