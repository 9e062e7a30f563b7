// Unit tests of the sweep's pure logic (eval/sweep.h): --vary parsing and grid expansion,
// --break rules, the breaking point, per-scene bootstrap CIs.
#include "eval/sweep.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace testbed {
namespace {

TEST(SweepVary, RangeIncludesBothEndsWithoutFloatingDrift) {
  const SweepAxis a = ParseVary("detector.trans_noise_m=0:0.03:0.005");
  EXPECT_EQ(a.key, "detector.trans_noise_m");
  ASSERT_EQ(a.values.size(), 7u);
  EXPECT_EQ(a.values[0], 0.0);
  EXPECT_EQ(a.values[3], 0.015);
  EXPECT_EQ(a.values[6], 0.03);
  const SweepAxis b = ParseVary("x=0:1:0.1");
  ASSERT_EQ(b.values.size(), 11u);
  EXPECT_EQ(b.values[3], 0.3);  // not 0.30000000000000004
  const SweepAxis c = ParseVary("x=4:1:-1");
  EXPECT_EQ(c.values, (std::vector<double>{4, 3, 2, 1}));
  const SweepAxis d = ParseVary("x=0:1:0.3");  // stops before passing b
  EXPECT_EQ(d.values, (std::vector<double>{0, 0.3, 0.6, 0.9}));
}

TEST(SweepVary, ListsKeepOrderAndDuplicates) {
  const SweepAxis a = ParseVary("scene.num_distractors=0, 4,2,4");
  EXPECT_EQ(a.values, (std::vector<double>{0, 4, 2, 4}));
  EXPECT_EQ(ParseVary("k=1e-3").values, (std::vector<double>{0.001}));
}

TEST(SweepVary, BadInputIsRejectedNamingTheArgument) {
  for (const char* bad : {"novalue", "=1,2", "k=", "k=1:2", "k=1:2:0", "k=2:1:1", "k=1,x", "k=0:1:1e-9", "k=a:b:c"}) {
    try {
      ParseVary(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("--vary '") + bad + "'"), std::string::npos) << e.what();
    }
  }
}

TEST(SweepGrid, CartesianProductRowMajor) {
  const std::vector<GridPoint> g = ExpandGrid({ParseVary("a=1,2"), ParseVary("b=10,20,30")});
  ASSERT_EQ(g.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(g[i].index, i);
  EXPECT_EQ(g[0].values, (std::vector<double>{1, 10}));
  EXPECT_EQ(g[1].values, (std::vector<double>{1, 20}));
  EXPECT_EQ(g[3].values, (std::vector<double>{2, 10}));
  EXPECT_EQ(g[5].values, (std::vector<double>{2, 30}));
  EXPECT_THROW(ExpandGrid({}), std::invalid_argument);
  EXPECT_THROW(ExpandGrid({ParseVary("a=1"), ParseVary("a=2")}), std::invalid_argument);
}

TEST(SweepBreak, ParsesAllComparisons) {
  BreakRule r = ParseBreakRule("recall<0.5");
  EXPECT_EQ(r.score, "recall");
  EXPECT_EQ(r.op, BreakRule::Op::kLess);
  EXPECT_EQ(r.level, 0.5);
  EXPECT_TRUE(r.Breaks(0.49));
  EXPECT_FALSE(r.Breaks(0.5));
  r = ParseBreakRule("time_per_image_s>=0.1");
  EXPECT_EQ(r.op, BreakRule::Op::kGreaterEqual);
  EXPECT_TRUE(r.Breaks(0.1));
  EXPECT_EQ(ParseBreakRule("auc<=0.2").op, BreakRule::Op::kLessEqual);
  EXPECT_EQ(ParseBreakRule("fppi>1").op, BreakRule::Op::kGreater);
  EXPECT_THROW(ParseBreakRule("recall"), std::invalid_argument);
  EXPECT_THROW(ParseBreakRule("<0.5"), std::invalid_argument);
  EXPECT_THROW(ParseBreakRule("recall<half"), std::invalid_argument);
}

TEST(SweepBreak, InterpolatesBetweenLastGoodAndFirstBadPoint) {
  const BreakRule r = ParseBreakRule("recall<0.5");
  const BreakingPoint bp = FindBreakingPoint({0, 1, 2, 3}, {1.0, 0.8, 0.4, 0.1}, r);
  ASSERT_TRUE(bp.found);
  EXPECT_EQ(bp.first_broken, 2);
  EXPECT_TRUE(bp.interpolated);
  EXPECT_NEAR(bp.knob, 1.75, 1e-12);  // 0.8 -> 0.4 crosses 0.5 three quarters of the way
  // Broken from the start: the first knob value.
  const BreakingPoint first = FindBreakingPoint({5, 6}, {0.2, 0.1}, r);
  ASSERT_TRUE(first.found);
  EXPECT_TRUE(first.at_first_point);
  EXPECT_EQ(first.knob, 5);
  // Never broken.
  EXPECT_FALSE(FindBreakingPoint({0, 1}, {0.9, 0.6}, r).found);
  // A recovery later does not matter: the first crossing counts. Missing scores skip.
  const BreakingPoint gap = FindBreakingPoint({0, 1, 2, 3}, {0.9, std::nullopt, 0.3, 0.9}, r);
  EXPECT_NEAR(gap.knob, 0 + (0.5 - 0.9) / (0.3 - 0.9) * 2, 1e-12);
  // Rising scores (time) with >.
  const BreakingPoint t = FindBreakingPoint({10, 20}, {0.05, 0.15}, ParseBreakRule("time_per_image_s>0.1"));
  EXPECT_NEAR(t.knob, 15, 1e-12);
  EXPECT_THROW(FindBreakingPoint({0}, {}, r), std::invalid_argument);
}

TEST(SweepBreak, InterpolationLiesBetweenTheBracketingKnobsForRandomCurves) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(0, 1);
  const BreakRule r = ParseBreakRule("recall<0.5");
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x;
    std::vector<std::optional<double>> y;
    double level = 1;
    for (int i = 0; i < 8; ++i) {
      x.push_back(i * 0.5);
      level -= 0.3 * u(gen);
      y.push_back(level);
    }
    const BreakingPoint bp = FindBreakingPoint(x, y, r);
    if (!bp.found) {
      for (const auto& v : y) EXPECT_GE(*v, 0.5);
      continue;
    }
    EXPECT_LT(*y[bp.first_broken], 0.5);
    if (bp.first_broken > 0) {
      EXPECT_GE(*y[bp.first_broken - 1], 0.5);
      EXPECT_GE(bp.knob, x[bp.first_broken - 1]);
      EXPECT_LE(bp.knob, x[bp.first_broken]);
    }
  }
}

TEST(SweepBootstrap, DeterministicAndCoversTheEstimate) {
  std::vector<std::pair<double, double>> units;
  for (int i = 0; i < 30; ++i) units.push_back({static_cast<double>(i % 4), 3.0 + (i % 2)});
  const Interval a = BootstrapRatioCi(units), b = BootstrapRatioCi(units);
  EXPECT_EQ(a.lo, b.lo);
  EXPECT_EQ(a.hi, b.hi);
  EXPECT_EQ(a.units, 30);
  double num = 0, den = 0;
  for (const auto& u : units) num += u.first, den += u.second;
  EXPECT_DOUBLE_EQ(a.estimate, num / den);
  EXPECT_LT(a.lo, a.estimate);
  EXPECT_GT(a.hi, a.estimate);
  // Another seed moves the ends a little, not the estimate.
  BootstrapOptions o;
  o.seed = 99;
  const Interval c = BootstrapRatioCi(units, o);
  EXPECT_EQ(c.estimate, a.estimate);
  EXPECT_NEAR(c.lo, a.lo, 0.05);
  // All units equal: no spread.
  const Interval d = BootstrapRatioCi({{1, 2}, {1, 2}, {1, 2}});
  EXPECT_DOUBLE_EQ(d.lo, 0.5);
  EXPECT_DOUBLE_EQ(d.hi, 0.5);
  EXPECT_EQ(BootstrapRatioCi({}).units, 0);
  EXPECT_THROW(BootstrapRatioCi({{-1, 2}}), std::invalid_argument);
  o.confidence = 1.5;
  EXPECT_THROW(BootstrapRatioCi(units, o), std::invalid_argument);
}

TEST(SweepBootstrap, IntervalShrinksWithMoreScenesAndCoversTheTruth) {
  // Scenes of 3 GTs, each recalled with p = 0.6: the 95 % interval should hold 0.6 in
  // most of 100 repetitions, and be narrower with 4x the scenes.
  std::mt19937 gen(11);
  std::bernoulli_distribution hit(0.6);
  auto draw = [&](int scenes) {
    std::vector<std::pair<double, double>> u;
    for (int s = 0; s < scenes; ++s) {
      int c = 0;
      for (int g = 0; g < 3; ++g) c += hit(gen);
      u.push_back({static_cast<double>(c), 3.0});
    }
    return u;
  };
  int covered = 0;
  double width_small = 0, width_large = 0;
  BootstrapOptions o;
  o.resamples = 400;
  for (int rep = 0; rep < 100; ++rep) {
    const Interval s = BootstrapRatioCi(draw(20), o);
    covered += s.lo <= 0.6 && 0.6 <= s.hi;
    width_small += s.hi - s.lo;
    const Interval l = BootstrapRatioCi(draw(80), o);
    width_large += l.hi - l.lo;
  }
  EXPECT_GE(covered, 85);
  EXPECT_LT(width_large, 0.7 * width_small);
}

TEST(SweepKnobs, MeasuredStatisticOfKnob) {
  EXPECT_EQ(MeasuredStatOfKnob("scene.visib_fract.min"), "visib_fract_mean");
  EXPECT_EQ(MeasuredStatOfKnob("scene.num_distractors"), "distractors_mean");
  EXPECT_EQ(MeasuredStatOfKnob("scene.camera.distance.max"), "camera_distance_mean");
  EXPECT_EQ(MeasuredStatOfKnob("scene.num_objects_x"), "");
  EXPECT_EQ(MeasuredStatOfKnob("detector.trans_noise_m"), "");
  EXPECT_EQ(KnobValueText(3), "3");
  EXPECT_EQ(KnobValueText(0.005), "0.005");
}

}  // namespace
}  // namespace testbed
