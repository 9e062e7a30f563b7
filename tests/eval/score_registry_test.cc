// The score registry (eval/score_registry.h): one line per SCORES.json score, and what the
// writer, the gate and the report read from it.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "eval/bop_scoring.h"
#include "eval/dataset_scoring.h"
#include "eval/score_registry.h"
#include "eval/scores_json.h"

namespace testbed {
namespace {

// Scores with every optional measure present (2D boxes, masks, times, VSD).
void FullScores(Bop19Scores* bop, MeasureScores* m) {
  bop->has_vsd = true;
  bop->bop19_average_recall = 0.5;
  bop->bop19_average_recall_vsd = 0.4;
  bop->average_time_per_image_s = 0.2;
  m->images = 3;
  m->recall = 0.7;
  m->detection_rate = 0.6;
  m->fppi = 1.5;
  m->time_per_image_s = 0.25;
  m->segmentation = SegmentationConfusion{2, 1, 1};
  m->classification = ClassificationAccuracy({{1, 1}, {2, 1}});
  // Paper 001 (issue 13): box precision and the place-localisation measure.
  m->box_precision = 0.3;
  m->places = PlaceScores{};
  m->places->median_position_error_m = 0.01;
  m->places->median_angle_error_deg = 0.5;
}

TEST(ScoreRegistry, KeysAreUniqueAndLinesComplete) {
  std::set<std::string> keys;
  for (const ScoreInfo& s : ScoreRegistry()) {
    EXPECT_TRUE(keys.insert(s.key).second) << "duplicate key " << s.key;
    EXPECT_NE(std::string(s.label), "") << s.key;
    EXPECT_NE(std::string(s.description), "") << s.key;
    EXPECT_EQ(FindScore(s.key), &s);
  }
  EXPECT_EQ(FindScore("breakdowns"), nullptr);
  EXPECT_EQ(FindScore("no_such_score"), nullptr);
}

TEST(ScoreRegistry, DirectionsAreSane) {
  for (const ScoreInfo& s : ScoreRegistry()) {
    SCOPED_TRACE(s.key);
    // A rate in [0, 1] is a quality: higher is better; never a count.
    if (s.rate) {
      EXPECT_EQ(s.direction, ScoreDirection::kHigherIsBetter);
      EXPECT_FALSE(s.count);
      EXPECT_EQ(std::string(s.unit), "");
    }
    // Times (seconds) are lower-is-better and not gated (they vary with the machine).
    if (std::string(s.unit) == "s") {
      EXPECT_EQ(s.direction, ScoreDirection::kLowerIsBetter);
      EXPECT_FALSE(s.gated);
    }
    // Counts have no direction and are not gated; gated scores have a direction.
    if (s.count) {
      EXPECT_EQ(s.direction, ScoreDirection::kNone);
    }
    if (s.gated) {
      EXPECT_NE(s.direction, ScoreDirection::kNone);
    }
    EXPECT_EQ(ScoreLowerIsBetter(s.key), s.direction == ScoreDirection::kLowerIsBetter);
  }
  EXPECT_TRUE(ScoreLowerIsBetter("fppi"));
  EXPECT_FALSE(ScoreLowerIsBetter("success_rate"));
  // Flattened keys outside the registry: a time is lower-is-better.
  EXPECT_TRUE(ScoreLowerIsBetter("detector_stats.refine_time_s"));
  EXPECT_FALSE(ScoreLowerIsBetter("detector_stats.inliers_mean"));
  EXPECT_TRUE(IsRateScore("guess_score"));
  EXPECT_FALSE(IsRateScore("fppi"));
  EXPECT_FALSE(IsRateScore("detector_stats.inliers_mean"));
  EXPECT_EQ(ScoreLabel("success_rate"), "success rate");
  EXPECT_EQ(ScoreLabel("detector_stats.x"), "detector_stats.x");
}

TEST(ScoreRegistry, EveryNumberTheWriterEmitsIsRegisteredAndBack) {
  Bop19Scores bop;
  MeasureScores m;
  FullScores(&bop, &m);
  const nlohmann::json j = nlohmann::json::parse(FormatScoresJson(bop, m));
  std::set<std::string> emitted;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!it.value().is_number()) continue;
    emitted.insert(it.key());
    EXPECT_NE(FindScore(it.key()), nullptr) << it.key() << " is written to SCORES.json but not registered";
  }
  for (const ScoreInfo& s : ScoreRegistry()) EXPECT_TRUE(emitted.count(s.key)) << s.key << " is not written";
  // Definitions: the registry's descriptions.
  for (const ScoreInfo& s : ScoreRegistry()) {
    if (!s.in_definitions) continue;
    ASSERT_TRUE(j["definitions"].contains(s.key)) << s.key;
    EXPECT_EQ(j["definitions"][s.key], s.description);
  }
  EXPECT_EQ(j["images"], 3);
  EXPECT_TRUE(j["images"].is_number_integer());
}

TEST(ScoreRegistry, ScoresThatDoNotApplyAreAbsent) {
  Bop19Scores bop;
  bop.has_vsd = false;
  MeasureScores m;
  const nlohmann::json j = nlohmann::json::parse(FormatScoresJson(bop, m));
  for (const char* k : {"bop19_average_recall_vsd", "detection_rate", "fppi", "time_per_image_s",
                        "segmentation_accuracy", "classification_accuracy", "bop19_average_time_per_image"}) {
    EXPECT_FALSE(j.contains(k)) << k;
  }
  EXPECT_TRUE(j.contains("bop19_average_recall"));
  EXPECT_TRUE(j.contains("success_rate"));
}

TEST(ScoreRegistry, ListsForTablesAndObjectives) {
  // The orders the report, `testbed runs`, the sweep and the optimiser show.
  const std::vector<std::string> objective = {
      "bop19_average_recall", "bop19_average_recall_vsd", "bop19_average_recall_mssd", "bop19_average_recall_mspd",
      "success_rate", "guess_score", "recognition_rate", "detection_rate", "precision", "recall", "fppi", "auc",
      "segmentation_accuracy", "classification_accuracy", "time_per_image_s"};
  EXPECT_EQ(ObjectiveScoreKeys(), objective);
  std::vector<std::string> headline = objective;
  headline.push_back("images");
  EXPECT_EQ(HeadlineScoreKeys(), headline);
  // Gated: every score with a direction but the times.
  std::vector<std::string> gated = objective;
  gated.pop_back();
  EXPECT_EQ(GatedScoreKeys(), gated);
  EXPECT_EQ(BinPlotScoreKeys(), (std::vector<std::string>{"bop19_average_recall", "recall", "recognition_rate",
                                                          "success_rate", "detection_rate", "precision"}));
}

TEST(ScoreRegistry, GateFollowsDirectionsAndSkipsTimes) {
  const std::string base = R"({"recall": 0.9, "fppi": 1.0, "time_per_image_s": 0.1, "images": 10,
                               "bop19_average_recall_mssd": 0.8, "not_a_score": 5})";
  const std::string now = R"({"recall": 0.8, "fppi": 1.5, "time_per_image_s": 9.0, "images": 1,
                              "bop19_average_recall_mssd": 0.79, "not_a_score": 0})";
  const std::vector<std::string> fails = RegressionsAgainstBaseline(now, base, 0.02);
  ASSERT_EQ(fails.size(), 2u);
  EXPECT_EQ(fails[0], "fppi 1.5000 > baseline 1.0000 + 0.0200");
  EXPECT_EQ(fails[1], "recall 0.8000 < baseline 0.9000 - 0.0200");
  EXPECT_TRUE(RegressionsAgainstBaseline(base, base, 0).empty());
}

}  // namespace
}  // namespace testbed
