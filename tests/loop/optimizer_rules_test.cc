// The optimiser's pure rules (tools/loop/optimizer.h): the neighbour rule of the search
// (one parameter at a time; integers +-1 and * / 1.5 from |v| >= 10; reals * (1 +- 0.15);
// a real at 0 has none; frozen keys), the --grid axis parser's errors, the objective names.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "tools/loop/optimizer.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {

using nlohmann::json;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

json FullSet(const std::string& detector, const json& changes) {
  json p = DefaultParamsJson(FindDetector(detector));
  for (auto it = changes.begin(); it != changes.end(); ++it) p[it.key()] = it.value();
  return p;
}

TEST(OptimizerRules, IntegerNeighboursStepAndScale) {
  const DetectorInfo& info = FindDetector("gt-perturbed");
  NeighbourOptions o;
  o.only = {"seed"};  // frozen by default, searched when named
  std::set<long long> seeds;
  for (const json& n : Neighbours(FullSet("gt-perturbed", {{"seed", 20}}), info, o)) {
    seeds.insert(n["seed"].get<long long>());
    EXPECT_EQ(ParamsDiff(n, FullSet("gt-perturbed", {{"seed", 20}})).size(), 1u) << n;
  }
  EXPECT_EQ(seeds, (std::set<long long>{13, 19, 21, 30}));
  // Below 10 only +-1.
  seeds.clear();
  for (const json& n : Neighbours(FullSet("gt-perturbed", {{"seed", 5}}), info, o)) seeds.insert(n["seed"].get<long long>());
  EXPECT_EQ(seeds, (std::set<long long>{4, 6}));
}

TEST(OptimizerRules, RealsStepRelativelyAndZeroHasNoNeighbour) {
  const DetectorInfo& info = FindDetector("gt-perturbed");
  NeighbourOptions o;
  o.only = {"trans_noise_m"};
  std::set<double> values;
  for (const json& n : Neighbours(FullSet("gt-perturbed", {{"trans_noise_m", 0.02}}), info, o)) {
    values.insert(n["trans_noise_m"].get<double>());
  }
  ASSERT_EQ(values.size(), 2u);
  EXPECT_NEAR(*values.begin(), 0.017, 1e-12);
  EXPECT_NEAR(*values.rbegin(), 0.023, 1e-12);
  o.only = {"rot_noise_deg"};
  EXPECT_TRUE(Neighbours(FullSet("gt-perturbed", {{"rot_noise_deg", 0}}), info, o).empty());
  // Frozen by default: seeds are never searched unless named.
  const std::vector<json> all = Neighbours(FullSet("gt-perturbed", {{"trans_noise_m", 0.02}}), info);
  EXPECT_EQ(all.size(), 2u);
  for (const json& n : all) {
    EXPECT_EQ(n["seed"], DefaultParamsJson(info)["seed"]) << n;
  }
}

TEST(OptimizerRules, GridAxisErrorsNameTheArgument) {
  const DetectorInfo& info = FindDetector("gt-perturbed");
  EXPECT_NE(ErrorOf([&] { ParseParamGridAxis("foo=1,2", info); }).find("'foo' is not a parameter"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParseParamGridAxis("trans_noise_m=a", info); }).find("'a' is not a number"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParseParamGridAxis("trans_noise_m", info); }).find("expected KEY=a:b:step or KEY=v1,v2"),
            std::string::npos);
  const ParamGridAxis a = ParseParamGridAxis("trans_noise_m=0.01,0.02", info);
  EXPECT_EQ(a.key, "trans_noise_m");
  ASSERT_EQ(a.values.size(), 2u);
  EXPECT_EQ(ExpandParamGrid({json::object()}, {a}).size(), 2u);
}

TEST(OptimizerRules, ObjectiveNames) {
  EXPECT_NO_THROW(CheckObjectiveName("success_rate"));
  EXPECT_NE(ErrorOf([] { CheckObjectiveName("bogus"); }).find("--score bogus"), std::string::npos);
  EXPECT_TRUE(ScoreLowerIsBetter("fppi"));
  EXPECT_FALSE(ScoreLowerIsBetter("recall"));
}

}  // namespace
}  // namespace testbed
