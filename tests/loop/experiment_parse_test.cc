// The experiment parser of tools/loop (tools/loop/experiment.h) on the core strict reader:
// bad files fail naming FILE and the JSON path (/arms/0/params, ...), and every shipped
// experiment file parses.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "core/json_error.h"
#include "tests/test_util.h"
#include "tools/loop/experiment.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

const char kHead[] = R"("name": "x", "preset": "tiny_test", "detector": "gt-perturbed", )";

std::string ErrorOf(const fs::path& file) {
  try {
    ParseExperiment(file);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(ExperimentParse, BadFilesNameTheFileAndTheJsonPath) {
  const fs::path dir = test::TempDir("bad");
  struct Case {
    std::string body, expect;
  };
  const Case cases[] = {
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a", "params": {"trans_noise_m": "big"}}])",
       ": /arms/0/params: "},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a", "scene": {"num_objects": -3}}])",
       ": /arms/0/scene: the patched preset is invalid"},
      {R"("columns": [{"key": "recall", "format": "pct"}], "arms": [{"id": "a"}])",
       ": /columns/0/format: \"pct\": expected percent, number, seconds, millimetres or count"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a"}],
          "ratios": [{"key": "recall", "numerator": "a", "denominator": "b"}])",
       ": /ratios/0/denominator: \"b\" is not an arm id"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a"}], "runz": 3)", ": /runz: unknown key"},
      {R"("columns": [], "arms": [{"id": "a"}])", ": /columns: needs at least one column"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a"}, {"id": "a"}])", ": /arms/1/id: \"a\" is used twice"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "A b"}])", ": /arms/0/id: \"A b\": use lower-case"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a"}], "runs": 0)", ": /runs: 0 is outside [1, 10000]"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a"}], "repeat": "detector_seeds")",
       ": /repeat: \"detector_seeds\": expected scenes or detector_seed"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a"}], "seed": 1.5)", ": /seed: must be an integer"},
      {R"("arms": [{"id": "a"}])", ": /columns: required key missing"},
      {R"("columns": [{"key": "recall"}], "arms": [{"id": "a", "seed": -1}])", ": /arms/0/seed: -1 is outside"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const fs::path file = dir / ("bad" + std::to_string(i++) + ".json");
    std::ofstream(file) << "{" << kHead << c.body << "}";
    const std::string error = ErrorOf(file);
    EXPECT_EQ(error.rfind(file.string() + c.expect, 0), 0u) << "want " << c.expect << "\ngot  " << error;
  }
  // Malformed text: FILE:LINE:COL.
  const fs::path broken = dir / "broken.json";
  std::ofstream(broken) << "{\"name\": \n";
  EXPECT_EQ(ErrorOf(broken).rfind(broken.string() + ":2:", 0), 0u) << ErrorOf(broken);
}

TEST(ExperimentParse, ArmsInheritAndMerge) {
  const fs::path file = test::TempDir("good") / "x.json";
  std::ofstream(file) << "{" << kHead << R"("params": {"rot_noise_deg": 1, "seed": 3}, "scenes": 4, "runs": 2,
      "columns": [{"key": "recall", "format": "percent", "missing": 0}],
      "arms": [{"id": "low", "params": {"trans_noise_m": 0.001}},
               {"id": "few", "label": "Few", "scenes": 2, "scene": {"num_objects": 1}}],
      "ratios": [{"key": "recall", "numerator": "few", "denominator": "low"}]})";
  const Experiment x = ParseExperiment(file);
  EXPECT_EQ(x.name, "x");
  EXPECT_EQ(x.title, "x");
  EXPECT_EQ(x.runs, 2);
  ASSERT_EQ(x.arms.size(), 2u);
  EXPECT_EQ(x.arms[0].scenes, 4);
  EXPECT_EQ(x.arms[1].scenes, 2);
  EXPECT_EQ(x.arms[0].params["rot_noise_deg"], 1);
  EXPECT_EQ(x.arms[0].params["trans_noise_m"], 0.001);
  EXPECT_FALSE(x.arms[1].params.contains("trans_noise_m"));
  EXPECT_EQ(x.arms[1].preset.num_objects.max, 1);
  EXPECT_EQ(x.arms[1].label, "Few");
  EXPECT_FALSE(x.arms[0].seed.has_value());
  ASSERT_TRUE(x.columns[0].missing.has_value());
  EXPECT_EQ(x.ratios[0].label, "few / low recall");
}

TEST(ExperimentParse, ShippedExperimentsParse) {
  std::set<std::string> names;
  for (const fs::path& f : ExperimentFiles()) names.insert(ParseExperiment(f).name);
  for (const char* name : {"tod_validation", "tod_lsh_vs_bf", "tod_orb_vs_sift", "tod_duplicates",
                           "tod_distractors", "tod_lookalike", "tod_ycb"}) {
    EXPECT_TRUE(names.count(name)) << name;
  }
  EXPECT_THROW(FindExperimentFile("no_such_experiment"), std::invalid_argument);
}

}  // namespace
}  // namespace testbed
