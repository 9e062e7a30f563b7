// The sweep's knob rules (tools/loop/sweep_knobs.h) and its up-front checks
// (tools/loop/sweep.h): valid keys, one knob applied to the documents, grid-axis and
// break-rule errors, a grid point's value rejected by the preset's own parser before any
// work.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "tests/test_util.h"
#include "tools/loop/sweep.h"
#include "tools/loop/sweep_knobs.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

SweepOptions TinyOptions(const fs::path& out) {
  SweepOptions o;
  o.preset = "tiny_test";
  o.detector = "gt-perturbed";
  o.scenes = 2;
  o.out = out;
  o.report = false;
  return o;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

bool Has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

TEST(SweepKnobs, ValidKeysOfPresetSensorAndDetector) {
  const SweepBase base = LoadSweepBase(TinyOptions(test::TempDir("keys")));
  EXPECT_TRUE(std::is_sorted(base.keys.begin(), base.keys.end()));
  for (const char* k : {"scene.num_objects", "scene.num_objects.min", "scene.visib_fract.min",
                        "scene.camera.distance.max", "scene.min_gap", "scene.camera.look_at_jitter",
                        "scene.lights.0.intensity", "sensor.resolution_scale", "detector.trans_noise_m",
                        "detector.miss_rate"}) {
    EXPECT_TRUE(Has(base.keys, k)) << k;
  }
  // tiny_test's lights are a list, not a randomisation object; the ideal sensor has no noise.
  EXPECT_FALSE(Has(base.keys, "scene.lights.count"));
  EXPECT_FALSE(Has(base.keys, "sensor.noise_scale"));
}

TEST(SweepKnobs, RangeEndsScalesAndDetectorIntegers) {
  SweepDocuments base;
  base.preset = {{"num_objects", 2}, {"camera", {{"intrinsics", {{"width", 64}, {"height", 48}, {"fx", 60},
                                                                 {"fy", 60}, {"cx", 31.5}, {"cy", 23.5}}}}}};
  base.sensor = {{"name", "s"}, {"stereo", {{"sigma_disparity_px", 0.2}}}, {"color", {{"sigma", 2}}}};
  base.specs = {ParamSpec{}, ParamSpec{}};
  base.specs[0].key = "k";
  base.specs[0].type = ParamSpec::Type::kInt;
  base.specs[1].key = "r";
  base.specs[1].type = ParamSpec::Type::kNumber;
  SweepDocuments d = base;
  ApplyKnob("scene.num_objects.max", 4, base, d);  // a number: both ends from it, one replaced
  EXPECT_EQ(d.preset["num_objects"], (json{{"min", 2}, {"max", 4}}));
  ApplyKnob("scene.yaw_deg.max", 90, base, d);     // absent: the default other end
  EXPECT_EQ(d.preset["yaw_deg"], (json{{"min", 0}, {"max", 90}}));
  ApplyKnob("scene.camera.distance", 0.5, base, d);
  EXPECT_EQ(d.preset["camera"]["distance"], 0.5);
  ApplyKnob("sensor.noise_scale", 3, base, d);
  EXPECT_DOUBLE_EQ(d.sensor["stereo"]["sigma_disparity_px"].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(d.sensor["color"]["sigma"].get<double>(), 6);
  ApplyKnob("sensor.resolution_scale", 0.5, base, d);  // the sensor has no intrinsics: the camera's
  EXPECT_EQ(d.preset["camera"]["intrinsics"]["width"], 32);
  EXPECT_DOUBLE_EQ(d.preset["camera"]["intrinsics"]["fx"].get<double>(), 30);
  EXPECT_DOUBLE_EQ(d.preset["camera"]["intrinsics"]["cx"].get<double>(), 15.5);  // (31.5 + 0.5) 0.5 - 0.5
  ApplyKnob("detector.k", 2.6, base, d);
  EXPECT_EQ(d.params["k"], 3);
  ApplyKnob("detector.r", 2.5, base, d);
  EXPECT_EQ(d.params["r"], 2.5);
}

TEST(SweepKnobs, ScaleIntrinsicsRoundsSizesAndShiftsCentres) {
  json k = {{"width", 640}, {"height", 480}, {"fx", 500}, {"fy", 500}, {"cx", 319.5}, {"cy", 239.5}};
  ScaleIntrinsics(k, 0.1);
  EXPECT_EQ(k["width"], 64);
  EXPECT_EQ(k["height"], 48);
  EXPECT_DOUBLE_EQ(k["fx"].get<double>(), 50);
  EXPECT_DOUBLE_EQ(k["cx"].get<double>(), 31.5);
  json tiny = {{"width", 3}};
  ScaleIntrinsics(tiny, 0.01);
  EXPECT_EQ(tiny["width"], 1);  // never below one pixel
}

TEST(SweepKnobs, BadAxesAndRulesAreRejectedWithTheValidChoices) {
  const std::vector<std::string> keys = {"detector.miss_rate", "scene.num_objects"};
  std::string e = ErrorOf([&] { ParseSweepAxes({"scene.nonsense=1:3:1"}, keys, "preset p and detector d"); });
  EXPECT_EQ(e, "--vary scene.nonsense: not a knob of preset p and detector d; valid keys: detector.miss_rate, "
               "scene.num_objects");
  EXPECT_NE(ErrorOf([&] { ParseSweepAxes({"scene.num_objects"}, keys, "p"); }), "");
  EXPECT_EQ(ParseSweepAxes({"scene.num_objects=1:3:1"}, keys, "p")[0].values, (std::vector<double>{1, 2, 3}));
  e = ErrorOf([] { ParseSweepBreakRule("recal<0.5"); });
  EXPECT_NE(e.find("--break recal<0.5: 'recal' is not a score; scores: bop19_average_recall"), std::string::npos) << e;
  EXPECT_EQ(ParseSweepBreakRule("recall<0.5").score, "recall");
  const std::vector<SweepAxis> axes = ParseSweepAxes({"scene.num_objects=1,2", "detector.miss_rate=0,1"}, keys, "p");
  EXPECT_EQ(BreakAxisIndex(axes, ""), 0);
  EXPECT_EQ(BreakAxisIndex(axes, "detector.miss_rate"), 1);
  EXPECT_EQ(ErrorOf([&] { BreakAxisIndex(axes, "scene.x"); }), "--break-axis scene.x: not one of the --vary keys");
}

TEST(SweepKnobs, AGridPointThePresetRejectsFailsBeforeAnyWork) {
  const fs::path out = test::TempDir("point", false);
  SweepOptions o = TinyOptions(out);
  o.vary = {"scene.num_objects=2:4:1"};  // tiny_test has 2 objects
  const SweepBase base = LoadSweepBase(o);
  const std::string e = ErrorOf([&] { RunKnobSweep(o, base); });
  EXPECT_NE(e.find("grid point 1 (scene.num_objects=3): "), std::string::npos) << e;
  EXPECT_NE(e.find("num_objects"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(out / "points"));
  o.vary = {"detector.miss_rate=0:2:1"};
  EXPECT_NE(ErrorOf([&] { RunKnobSweep(o, base); }).find("miss_rate"), std::string::npos);
  o.vary = {};
  EXPECT_EQ(ErrorOf([&] { RunKnobSweep(o, base); }), "--vary is required (see --help; --list-keys lists the keys)");
  EXPECT_FALSE(fs::exists(out / "points"));
}

TEST(SweepKnobs, PerSceneRecallReadsTheSceneBreakdown) {
  const json scores = {{"breakdowns", {{"knobs", {{"scene", {{"000000", {{"correct", 1}, {"gts", 2}}},
                                                             {"000001", {{"correct", 3}, {"gts", 3}}}}}}}}}};
  EXPECT_EQ(PerSceneRecall(scores), (std::vector<std::pair<double, double>>{{1, 2}, {3, 3}}));
  EXPECT_TRUE(PerSceneRecall(json::object()).empty());
  EXPECT_EQ(MeasuredStats(test::TempDir("none")), json::object());
}

}  // namespace
}  // namespace testbed
