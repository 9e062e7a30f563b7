// End-to-end tests of `testbed sweep`: a gt-perturbed translation-noise sweep gives a
// monotone recall curve whose breaking point is the noise level the perturbation implies;
// equal knob values give equal scores; an interrupted (killed) and resumed sweep, and a
// sharded one, equal an uninterrupted one; a bad key is rejected up front with the list
// of valid keys; the measured knob value is recorded beside the requested one.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;

namespace {

using cli_test::Result;
using cli_test::ReadJson;
using cli_test::RunTestbed;


const fs::path& Root() {
  static const fs::path root = cli_test::MakeTempRoot("testbed_sweep");
  return root;
}

// Three built-in objects without symmetries (tea box, wrench, stapler: ADD, not ADD-S, so a
// translation error e gives ADD = |e| exactly), all in every scene, on a small ideal camera.
const fs::path& Preset() {
  static const fs::path p = [] {
    const fs::path f = Root() / "sweep_test_preset.json";
    std::ofstream(f) << R"({
  "name": "sweep_test", "description": "test only", "generator": "tabletop",
  "objects": [3, 10, 11], "num_objects": 3,
  "distractors": [1, 2], "num_distractors": {"min": 0, "max": 0},
  "support": {"enabled": true, "size_x": 0.8, "size_y": 0.6, "texture": "wood",
              "color": [0.55, 0.42, 0.3], "texture_scale": 0.5},
  "placement_area": {"size_x": 0.5, "size_y": 0.4},
  "background": [0.35, 0.37, 0.4],
  "lights": [{"type": "directional", "direction": [0.3, 0.2, -1.0], "intensity": 0.8}],
  "ambient": 0.3,
  "camera": {"sensor": "ideal",
             "intrinsics": {"width": 128, "height": 96, "fx": 110, "fy": 110, "cx": 63.5, "cy": 47.5},
             "distance": {"min": 0.8, "max": 0.9}, "elevation_deg": {"min": 55, "max": 70}}
})";
    return f;
  }();
  return p;
}

std::string Common() { return "--preset " + Preset().string() + " --detector gt-perturbed --no-vsd --no-report "; }

// CDF of the chi distribution with 3 degrees of freedom (|e| / sigma for e ~ N(0, sigma^2 I3)).
double Chi3Cdf(double x) {
  return std::erf(x / std::sqrt(2.0)) - std::sqrt(2.0 / M_PI) * x * std::exp(-x * x / 2);
}

// Numeric scores of a point without the measured times (which vary from run to run).
std::map<std::string, double> Scores(const nlohmann::json& row) {
  std::map<std::string, double> out;
  for (const auto& [k, v] : row.at("scores").items()) {
    if (k.find("time") == std::string::npos) out[k] = v.get<double>();
  }
  return out;
}

TEST(SweepCli, NoiseSweepGivesMonotoneRecallAndTheImpliedBreakingPoint) {
  const fs::path out = Root() / "noise";
  const Result r = RunTestbed("sweep " + Common() + "--vary detector.trans_noise_m=0:0.03:0.0025 --scenes 30 --seed 5 " +
                       "--break 'recall<0.5' --threads 2 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("sweep overhead"), std::string::npos) << r.out;
  const nlohmann::json s = ReadJson(out / "sweep.json");
  ASSERT_TRUE(s.at("complete").get<bool>());
  const nlohmann::json& pts = s.at("points");
  ASSERT_EQ(pts.size(), 13u);

  // Valid GTs (every one is recalled at zero noise) and their objects' diameters.
  const fs::path ds = out / "points" / "0000" / "dataset";
  const nlohmann::json info = ReadJson(ds / "models" / "models_info.json");
  std::vector<double> diam_m;
  for (const auto& t : ReadJson(ds / "test_targets_bop19.json")) {
    for (int k = 0; k < t.at("inst_count").get<int>(); ++k) {
      diam_m.push_back(info.at(std::to_string(t.at("obj_id").get<int>())).at("diameter").get<double>() / 1000);
    }
  }
  ASSERT_GE(diam_m.size(), 60u);
  EXPECT_NEAR(pts[0].at("scores").at("recall").get<double>(), 1.0, 1e-9);
  // Expected recall at sigma: mean over GTs of P(|e| < 0.1 d) = Chi3Cdf(0.1 d / sigma).
  auto expected = [&](double sigma) {
    if (sigma <= 0) return 1.0;
    double sum = 0;
    for (double d : diam_m) sum += Chi3Cdf(0.1 * d / sigma);
    return sum / diam_m.size();
  };
  const double n = static_cast<double>(diam_m.size());
  double prev = 2;
  for (const auto& p : pts) {
    const double sigma = p.at("knobs").at("detector.trans_noise_m").get<double>();
    const double rec = p.at("scores").at("recall").get<double>();
    EXPECT_LE(rec, prev + 1e-12) << "recall rises at sigma " << sigma;  // same draws, scaled: monotone
    prev = rec;
    const double e = expected(sigma);
    EXPECT_NEAR(rec, e, 4 * std::sqrt(e * (1 - e) / n) + 0.02) << "sigma " << sigma;
    const double lo = p.at("ci").at("recall").at("lo").get<double>(), hi = p.at("ci").at("recall").at("hi").get<double>();
    EXPECT_LE(lo, rec + 1e-12);
    EXPECT_GE(hi, rec - 1e-12);
  }
  // The implied breaking point: expected(sigma) = 0.5, by bisection.
  double a = 1e-4, b = 0.1;
  for (int i = 0; i < 100; ++i) {
    const double m = 0.5 * (a + b);
    (expected(m) < 0.5 ? b : a) = m;
  }
  const nlohmann::json& bp = s.at("breaking_points").at(0);
  ASSERT_TRUE(bp.at("found").get<bool>()) << bp.dump();
  EXPECT_NEAR(bp.at("knob").get<double>(), a, 0.15 * a) << "implied " << a;
  EXPECT_TRUE(bp.at("interpolated").get<bool>());

  // Measured overhead is reported and small.
  EXPECT_LT(s.at("timing").at("overhead_fraction").get<double>(), 0.05) << s.at("timing").dump();
  // One database run per point, kind sweep.
  const Result runs = RunTestbed("runs list --kind sweep --db " + (Root() / "experiments.sqlite").string());
  ASSERT_EQ(runs.code, 0) << runs.out;
  // The report of the sweep folder.
  const Result rep = RunTestbed("report " + out.string() + " --json");
  ASSERT_EQ(rep.code, 0) << rep.out;
  EXPECT_NE(rep.out.find("sweep_break"), std::string::npos) << rep.out;
  EXPECT_TRUE(fs::exists(out / "report" / "index.html"));
}

TEST(SweepCli, EqualKnobsEqualScoresAndResumedOrShardedEqualsUninterrupted) {
  const std::string args = "sweep " + Common() + "--vary detector.trans_noise_m=0.012,0.004,0.012 " +
                           "--vary detector.rot_noise_deg=0,8 --scenes 8 --seed 3 ";
  const fs::path a = Root() / "full", b = Root() / "resumed", c = Root() / "sharded";
  Result r = RunTestbed(args + "--threads 1 --out " + a.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json sa = ReadJson(a / "sweep.json");
  ASSERT_EQ(sa.at("points").size(), 6u);
  // Points 0/4 and 1/5 have the same knob values.
  EXPECT_EQ(Scores(sa["points"][0]), Scores(sa["points"][4]));
  EXPECT_EQ(Scores(sa["points"][1]), Scores(sa["points"][5]));
  EXPECT_NE(Scores(sa["points"][0]), Scores(sa["points"][2]));

  // Killed part-way (wherever that happens), then one more point, then the rest.
  RunTestbed(args + "--threads 2 --out " + b.string(), "timeout -s KILL 4 ");
  r = RunTestbed(args + "--threads 2 --max-points 1 --out " + b.string());
  ASSERT_EQ(r.code, 0) << r.out;
  r = RunTestbed(args + "--threads 2 --out " + b.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("kept"), std::string::npos) << r.out;
  // Two shards into one folder.
  ASSERT_EQ(RunTestbed(args + "--shard 1/2 --out " + c.string()).code, 0);
  r = RunTestbed(args + "--shard 0/2 --out " + c.string());
  ASSERT_EQ(r.code, 0) << r.out;
  for (const fs::path& other : {b, c}) {
    const nlohmann::json so = ReadJson(other / "sweep.json");
    ASSERT_TRUE(so.at("complete").get<bool>()) << other;
    ASSERT_EQ(so.at("points").size(), 6u);
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(Scores(sa["points"][i]), Scores(so["points"][i])) << other << " point " << i;
      EXPECT_EQ(sa["points"][i]["ci"], so["points"][i]["ci"]) << other << " point " << i;
      EXPECT_EQ(sa["points"][i]["measured"], so["points"][i]["measured"]) << other << " point " << i;
    }
    EXPECT_EQ(sa["breaking_points"], so["breaking_points"]) << other;
  }
  // The same folder refuses a different sweep.
  r = RunTestbed("sweep " + Common() + "--vary detector.trans_noise_m=0.1 --scenes 8 --seed 3 --out " + a.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("different sweep"), std::string::npos) << r.out;
}

TEST(SweepCli, BadKeyIsRejectedUpFrontWithTheValidKeys) {
  const fs::path out = Root() / "bad";
  Result r = RunTestbed("sweep " + Common() + "--vary scene.nonsense=1:3:1 --scenes 2 --out " + out.string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--vary scene.nonsense"), std::string::npos) << r.out;
  for (const char* k : {"valid keys:", "scene.num_objects", "scene.visib_fract.min", "scene.camera.distance.max",
                        "sensor.resolution_scale", "detector.trans_noise_m", "detector.miss_rate"}) {
    EXPECT_NE(r.out.find(k), std::string::npos) << k << " in " << r.out;
  }
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;  // one line
  EXPECT_FALSE(fs::exists(out / "points"));                              // before any work
  // The other up-front rules (a grid point the preset rejects, break rules) are unit tests
  // of tools/loop (tests/loop/sweep_knobs_test.cc).
}

TEST(SweepCli, MeasuredKnobIsRecordedBesideTheRequestedOne) {
  const fs::path out = Root() / "distractors";
  const Result r = RunTestbed("sweep " + Common() + "--vary scene.num_distractors=0:2:1 --vary scene.visib_fract.min=0,0.3 "
                       "--scenes 4 --seed 2 --threads 2 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json s = ReadJson(out / "sweep.json");
  ASSERT_EQ(s.at("points").size(), 6u);
  for (const auto& p : s.at("points")) {
    const double want = p.at("knobs").at("scene.num_distractors").get<double>();
    EXPECT_EQ(p.at("measured_knobs").at("scene.num_distractors").at("stat"), "distractors_mean");
    const double got = p.at("measured_knobs").at("scene.num_distractors").at("value").get<double>();
    EXPECT_LE(got, want);  // a distractor that does not fit is dropped (with a warning)
    EXPECT_GE(got, want - 0.5);
    EXPECT_TRUE(p.at("measured_knobs").contains("scene.visib_fract.min"));
    EXPECT_TRUE(p.at("measured").contains("clutter_mean"));
    // Zero noise: every target found; distractors are not targets.
    EXPECT_NEAR(p.at("scores").at("recall").get<double>(), 1.0, 1e-9) << p.dump();
  }
  // More distractors: more clutter (same layouts' seeds, more edges off the targets).
  EXPECT_GT(s["points"][4]["measured"]["clutter_mean"].get<double>(),
            s["points"][0]["measured"]["clutter_mean"].get<double>());
}

}  // namespace
