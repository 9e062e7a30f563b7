// Recall vs time budget and frames between correct detections (paper 000), wired into
// ComputeMeasures / SCORES.json.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eval/bop_scoring.h"
#include "eval/measures.h"
#include "tests/eval/eval_test_util.h"

namespace testbed {
namespace {

TEST(MeasuresBudgetGaps, BudgetCurveAndFrameGapsFollowTimesAndMisses) {
  const auto root = eval_test::TempDir("budget_gaps");
  eval_test::GenerateDataset(root, 2, 11);  // 2 scenes x 3 frames
  const BopReader reader(root);
  std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
  // Image k of scene s takes 0.1 * (1 + 3 s + k) s; scene 0 misses its middle frame.
  std::vector<PoseEstimate> kept;
  for (PoseEstimate e : ests) {
    e.time_s = 0.1 * (1 + 3 * e.scene_id + e.im_id);
    if (e.scene_id == 0 && e.im_id == 1) continue;
    kept.push_back(e);
  }
  const MeasureScores m = ComputeMeasures(reader, "test", kept, nullptr);
  ASSERT_GT(m.valid_gts, 0);
  ASSERT_EQ(m.images, 6);

  // Budgets are the distinct image times that are known (5 images have results).
  ASSERT_EQ(m.recall_vs_budget.size(), 5u);
  double last_recall = -1;
  for (const BudgetPoint& b : m.recall_vs_budget) {
    EXPECT_GE(b.recall, last_recall);  // monotone
    last_recall = b.recall;
    EXPECT_DOUBLE_EQ(b.precision, 1.0);  // GT poses are all correct
  }
  EXPECT_NEAR(m.recall_vs_budget.front().budget_s, 0.1, 1e-12);
  EXPECT_NEAR(m.recall_vs_budget.back().budget_s, 0.6, 1e-12);
  EXPECT_NEAR(m.recall_vs_budget.back().recall, m.recall, 1e-12);  // slowest image: all in
  EXPECT_LT(m.recall_vs_budget.front().recall, m.recall);

  // Scene 0: correct, miss, correct -> one gap of 1; scene 1: three correct -> two gaps of 0.
  ASSERT_TRUE(m.frame_gaps.has_value());
  EXPECT_EQ(m.frame_gaps->correct_frames, 5);
  EXPECT_EQ(m.frame_gaps->histogram.at(1), 1);
  EXPECT_EQ(m.frame_gaps->histogram.at(0), 2);
  EXPECT_EQ(m.frame_gaps->max_gap, 1);
  EXPECT_NEAR(m.frame_gaps->mean_gap, 1.0 / 3, 1e-12);
  EXPECT_EQ(m.frame_gaps->leading + m.frame_gaps->trailing, 0);

  const nlohmann::json j = nlohmann::json::parse(FormatScoresJson(Bop19Scores{}, m));
  ASSERT_TRUE(j.contains("recall_vs_time_budget"));
  EXPECT_EQ(j["recall_vs_time_budget"].size(), 5u);
  EXPECT_EQ(j["frames_between_detections"]["histogram"]["1"].get<int>(), 1);

  // Unknown times: no budget curve (absent, not zero).
  for (PoseEstimate& e : kept) e.time_s = -1;
  const MeasureScores u = ComputeMeasures(reader, "test", kept, nullptr);
  EXPECT_TRUE(u.recall_vs_budget.empty());
  EXPECT_FALSE(nlohmann::json::parse(FormatScoresJson(Bop19Scores{}, u)).contains("recall_vs_time_budget"));
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace testbed
