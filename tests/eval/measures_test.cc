// Hand-computed checks of the papers' measures (eval/measures.h).
#include <gtest/gtest.h>

#include <cmath>

#include "eval/measures.h"

namespace testbed {
namespace {

TEST(Measures, BoxIoUByHand) {
  // [0,10)x[0,10) vs [5,15)x[0,10): overlap 50, union 150.
  EXPECT_NEAR(BoxIoU({0, 0, 10, 10}, {5, 0, 10, 10}), 1.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {0, 0, 10, 10}), 1.0);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 10, 10}, {20, 20, 5, 5}), 0.0);
  EXPECT_DOUBLE_EQ(BoxIoU({0, 0, 0, 0}, {0, 0, 0, 0}), 0.0);
  const auto e = BopBoxExtent({3, 4, 9, 19});  // xmax - xmin = 9: 10 pixels wide
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ((*e)[2], 10.0);
  EXPECT_EQ((*e)[3], 20.0);
  EXPECT_FALSE(BopBoxExtent({-1, -1, -1, -1}).has_value());
}

TEST(Measures, GreedyMatchTakesLowestErrorInScoreOrder) {
  // Estimate 1 (score 0.9) goes first and takes GT 0 (error 0.1 < 0.3); estimate 0 then
  // has only GT 1 at 0.5, not below 0.4: unmatched.
  const std::vector<double> scores = {0.5, 0.9};
  const std::vector<std::vector<double>> err = {{0.05, 0.5}, {0.1, 0.3}};
  EXPECT_EQ(GreedyMatch(scores, err, 0.4), (std::vector<int>{-1, 0}));
  EXPECT_EQ(GreedyMatch(scores, err, 0.6), (std::vector<int>{1, 0}));
  // Strict vs inclusive threshold.
  EXPECT_EQ(GreedyMatch({1.0}, {{0.5}}, 0.5), (std::vector<int>{-1}));
  EXPECT_EQ(GreedyMatch({1.0}, {{0.5}}, 0.5, true), (std::vector<int>{0}));
}

TEST(Measures, PrecisionRecallAndAreaByHand) {
  // Ranked: TP, FP, TP with 4 positives. Points: (0.25, 1), (0.25, 0.5), (0.5, 2/3).
  const auto c = PrecisionRecallCurve({{0.7, true}, {0.9, true}, {0.8, false}}, 4);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_DOUBLE_EQ(c[0].recall, 0.25);
  EXPECT_DOUBLE_EQ(c[0].precision, 1.0);
  EXPECT_DOUBLE_EQ(c[1].precision, 0.5);
  EXPECT_DOUBLE_EQ(c[2].recall, 0.5);
  EXPECT_NEAR(c[2].precision, 2.0 / 3, 1e-12);
  // AP = 0.25 * 1 + 0.25 * 2/3.
  EXPECT_NEAR(AreaUnderPr(c), 0.25 + 0.25 * 2.0 / 3, 1e-12);
  EXPECT_EQ(AreaUnderPr({}), 0.0);
  // Perfect ranking of every positive: area 1.
  EXPECT_NEAR(AreaUnderPr(PrecisionRecallCurve({{1, true}, {0.5, true}}, 2)), 1.0, 1e-12);
}

TEST(Measures, GuessScoreCases) {
  EXPECT_EQ(GuessScore(false, false, false, 0, 0), 1.0);  // empty scene, no guess
  EXPECT_EQ(GuessScore(false, true, false, 0, 0), 0.0);   // guessed an absent object
  EXPECT_EQ(GuessScore(true, true, false, 0, 0), 0.0);
  EXPECT_EQ(GuessScore(true, false, false, 0, 0), 0.0);   // nothing guessed
  // e_t = 1.5 cm, e_a = pi/18: 1 - (0.25 + 0.25) = 0.5.
  EXPECT_NEAR(GuessScore(true, true, true, 0.015, M_PI / 18), 0.5, 1e-12);
  EXPECT_EQ(GuessScore(true, true, true, 0.05, 0), 0.0);  // clamped at 0
}

TEST(Measures, MinSymmetryErrorUsesTheBestSymmetry) {
  Eigen::Isometry3d gt = Eigen::Isometry3d::Identity();
  gt.translation() = Eigen::Vector3d(0, 0, 1);
  Eigen::Isometry3d est = gt;
  est.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  est.translation() += Eigen::Vector3d(0.003, 0, 0);
  RtError e = MinSymmetryRtError(est, gt, {}, 0.005, 7.5 * M_PI / 180);
  EXPECT_NEAR(e.rot_rad, M_PI, 1e-9);
  Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();
  flip.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  e = MinSymmetryRtError(est, gt, {Eigen::Isometry3d::Identity(), flip}, 0.005, 7.5 * M_PI / 180);
  EXPECT_NEAR(e.rot_rad, 0, 1e-7);
  EXPECT_NEAR(e.trans_m, 0.003, 1e-12);
}

TEST(Measures, MedianAndBins) {
  EXPECT_EQ(Median({3, 1, 2}), 2.0);
  EXPECT_EQ(Median({4, 1, 2, 3}), 2.5);
  EXPECT_EQ(Median({}), 0.0);
  EXPECT_EQ(BinIndex({0, 0.5, 1}, 0.5), 1);
  EXPECT_EQ(BinIndex({0, 0.5, 1}, 0.0), 0);
  EXPECT_EQ(BinIndex({0, 0.5, 1}, 1.0), -1);
}

TEST(Measures, SegmentationConfusionFromPositionsByHand) {
  // Items at x = 0, 1, 2 m; segments near item 0 (3 cm), near item 1 (20 cm: too far at
  // 10 cm), and one in empty space. TP 1 (item 0), FN 2 (items 1, 2), FP 2.
  const std::vector<Eigen::Vector3d> items = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  const std::vector<Eigen::Vector3d> segs = {{0.03, 0, 0}, {1.2, 0, 0}, {5, 5, 5}};
  std::vector<int> g2s;
  SegmentationConfusion c = SegmentationFromPositions(items, segs, 0.10, &g2s);
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fn, 2);
  EXPECT_EQ(c.fp, 2);
  EXPECT_DOUBLE_EQ(c.Accuracy(), 1.0 / 5);
  EXPECT_EQ(g2s, (std::vector<int>{0, -1, -1}));
  // At 25 cm item 1 is segmented too: TP 2, FN 1, FP 1 -> 2 / 4.
  c = SegmentationFromPositions(items, segs, 0.25);
  EXPECT_DOUBLE_EQ(c.Accuracy(), 0.5);
  // One segment between two items goes to the nearer; the other item is FN.
  c = SegmentationFromPositions({{0, 0, 0}, {0.1, 0, 0}}, {{0.06, 0, 0}}, 0.1, &g2s);
  EXPECT_EQ(g2s, (std::vector<int>{-1, 0}));
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fn, 1);
  EXPECT_EQ(c.fp, 0);
  // Nothing present, nothing segmented: accuracy 1; pooled counts add up.
  EXPECT_DOUBLE_EQ(SegmentationFromPositions({}, {}, 0.1).Accuracy(), 1.0);
  SegmentationConfusion all;
  all += SegmentationFromPositions({}, {{0, 0, 0}}, 0.1);  // FP 1
  all += SegmentationFromPositions({{0, 0, 0}}, {{0, 0, 0}}, 0.1);  // TP 1
  EXPECT_EQ(all.tp, 1);
  EXPECT_EQ(all.fp, 1);
  EXPECT_DOUBLE_EQ(all.Accuracy(), 0.5);
}

TEST(Measures, SegmentationConfusionFromMasksByHand) {
  // 1 x 8 image. GT item A = pixels 0-3, item B = pixels 6-7.
  const PixelMask a = {1, 1, 1, 1, 0, 0, 0, 0}, b = {0, 0, 0, 0, 0, 0, 1, 1};
  const PixelMask s1 = {0, 1, 1, 1, 1, 0, 0, 0};  // IoU with A: 3 / 5 = 0.6
  const PixelMask s2 = {0, 0, 0, 0, 0, 1, 1, 0};  // IoU with B: 1 / 3
  EXPECT_DOUBLE_EQ(MaskIoU(a, s1), 0.6);
  EXPECT_DOUBLE_EQ(MaskIoU(b, s2), 1.0 / 3);
  SegmentationConfusion c = SegmentationFromMasks({a, b}, {s1, s2}, 0.5);
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fn, 1);
  EXPECT_EQ(c.fp, 1);
  EXPECT_DOUBLE_EQ(c.Accuracy(), 1.0 / 3);
  // Exactly at the threshold counts (IoU >= min_iou).
  EXPECT_EQ(SegmentationFromMasks({a, b}, {s1, s2}, 0.6).tp, 1);
  EXPECT_EQ(SegmentationFromMasks({a, b}, {s1, s2}, 1.0 / 3).tp, 2);
  EXPECT_THROW(MaskIoU(a, PixelMask(3, 1)), std::invalid_argument);
}

TEST(Measures, ClassificationAccuracyByHand) {
  // Class 1: 3 samples, 2 right; class 2: 1 sample, wrong (as 1); class 3: 2 of 2.
  const auto c = ClassificationAccuracy({{1, 1}, {1, 1}, {1, 3}, {2, 1}, {3, 3}, {3, 3}});
  ASSERT_EQ(c.per_class.size(), 3u);
  EXPECT_NEAR(c.per_class.at(1).accuracy, 2.0 / 3, 1e-12);
  EXPECT_EQ(c.per_class.at(2).accuracy, 0.0);
  EXPECT_EQ(c.per_class.at(3).accuracy, 1.0);
  EXPECT_NEAR(c.mean_class_accuracy, (2.0 / 3 + 0 + 1) / 3, 1e-12);
  EXPECT_NEAR(c.overall_accuracy, 4.0 / 6, 1e-12);
  EXPECT_EQ(c.confusion.at(1).at(1), 2);
  EXPECT_EQ(c.confusion.at(1).at(3), 1);
  EXPECT_EQ(c.confusion.at(2).at(1), 1);
  EXPECT_EQ(c.confusion.at(3).at(3), 2);
  EXPECT_EQ(ClassificationAccuracy({}).mean_class_accuracy, 0.0);
}

TEST(Measures, RecallPrecisionVsTimeBudgetByHand) {
  // Image 1: 2 objects; correct at 0.01 s, wrong at 0.03 s, correct at 0.06 s.
  // Image 2: 1 object; correct at 0.02 s.
  const std::vector<TimedImage> images = {{2, {{0.01, true}, {0.03, false}, {0.06, true}}},
                                          {1, {{0.02, true}}}};
  const auto c = RecallPrecisionVsBudget(images, {0.005, 0.02, 1.0 / 30, 0.1});
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0].detections, 0);
  EXPECT_EQ(c[0].recall, 0.0);
  EXPECT_EQ(c[0].precision, 0.0);
  EXPECT_EQ(c[1].detections, 2);  // 0.01 and 0.02 (budget inclusive)
  EXPECT_NEAR(c[1].recall, 2.0 / 3, 1e-12);
  EXPECT_EQ(c[1].precision, 1.0);
  EXPECT_EQ(c[2].detections, 3);  // 30 fps: + the wrong one at 0.03
  EXPECT_NEAR(c[2].recall, 2.0 / 3, 1e-12);
  EXPECT_NEAR(c[2].precision, 2.0 / 3, 1e-12);
  EXPECT_EQ(c[3].correct, 3);
  EXPECT_EQ(c[3].recall, 1.0);
  EXPECT_EQ(c[3].precision, 0.75);
}

TEST(Measures, FramesBetweenCorrectDetectionsByHand) {
  // Frames: . X X . . X . . . X .   correct at 1, 2, 5, 9: gaps 0, 2, 3.
  const std::vector<bool> f = {false, true, true, false, false, true, false, false, false, true, false};
  const FrameGapHistogram h = FramesBetweenCorrect(f);
  EXPECT_EQ(h.correct_frames, 4);
  EXPECT_EQ(h.histogram, (std::map<int, int>{{0, 1}, {2, 1}, {3, 1}}));
  EXPECT_EQ(h.leading, 1);
  EXPECT_EQ(h.trailing, 1);
  EXPECT_EQ(h.max_gap, 3);
  EXPECT_NEAR(h.mean_gap, 5.0 / 3, 1e-12);
  const FrameGapHistogram none = FramesBetweenCorrect({false, false, false});
  EXPECT_TRUE(none.histogram.empty());
  EXPECT_EQ(none.leading, 3);
  EXPECT_EQ(none.correct_frames, 0);
  const FrameGapHistogram every = FramesBetweenCorrect({true, true, true});
  EXPECT_EQ(every.histogram, (std::map<int, int>{{0, 2}}));
  EXPECT_EQ(every.leading + every.trailing, 0);
}

TEST(Measures, BaselineGate) {
  const std::string base = R"({"recall": 0.9, "fppi": 0.5, "time_per_image_s": 0.1, "images": 10, "bop19_average_recall": 0.8})";
  EXPECT_TRUE(RegressionsAgainstBaseline(
                  R"({"recall": 0.89, "fppi": 0.51, "time_per_image_s": 9, "images": 1, "bop19_average_recall": 0.8})",
                  base, 0.02).empty());
  const auto d = RegressionsAgainstBaseline(R"({"recall": 0.7, "fppi": 0.6, "bop19_average_recall": 0.9})", base, 0.02);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NE(d[0].find("fppi"), std::string::npos);
  EXPECT_NE(d[1].find("recall"), std::string::npos);
  EXPECT_THROW(RegressionsAgainstBaseline("{}", "{oops", 0.02, "b.json"), std::invalid_argument);
}

// A baseline that is not the scores of the same kind of run is refused, naming the field
// (issue 19, item 3: `{}`, a bench.json or {"recall": "high"} used to pass the gate).
TEST(Measures, BaselineGateRefusesOtherFiles) {
  const std::string now = R"({"recall": 0.0, "bop19_average_recall": 0.0, "dataset_identity": {"seed": 4}})";
  auto message = [&](const std::string& baseline) {
    try {
      RegressionsAgainstBaseline(now, baseline, 0.02, "b.json");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("{}"), "b.json: /bop19_average_recall: missing (a baseline is the SCORES.json of the same kind of run)");
  EXPECT_EQ(message(R"({"bop19_average_recall": 0.5, "recall": "high"})"),
            "b.json: /recall: expected a number, got string");
  EXPECT_EQ(message(R"({"bop19_average_recall": 0.5, "recall": 0.5, "fppi": 0.1})"), "accepted");  // extra: skipped
  EXPECT_NE(message(R"({"bop19_average_recall": 0.5, "recall": 0.5, "dataset_identity": {"seed": 3}})")
                .find("b.json: /dataset_identity: scores of another dataset"),
            std::string::npos);
  // The same kind of run: compared, and the drop found.
  EXPECT_EQ(RegressionsAgainstBaseline(now, R"({"bop19_average_recall": 0.5, "recall": 0.0,
                                              "dataset_identity": {"seed": 4}})", 0.02).size(), 1u);
}

}  // namespace
}  // namespace testbed
