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

TEST(Measures, BaselineGate) {
  const std::string base = R"({"recall": 0.9, "fppi": 0.5, "time_per_image_s": 0.1, "images": 10, "bop19_average_recall": 0.8})";
  EXPECT_TRUE(RegressionsAgainstBaseline(
                  R"({"recall": 0.89, "fppi": 0.51, "time_per_image_s": 9, "images": 1, "bop19_average_recall": 0.8})",
                  base, 0.02).empty());
  const auto d = RegressionsAgainstBaseline(R"({"recall": 0.7, "fppi": 0.6, "bop19_average_recall": 0.9})", base, 0.02);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NE(d[0].find("fppi"), std::string::npos);
  EXPECT_NE(d[1].find("recall"), std::string::npos);
  // Keys missing on one side are not compared.
  EXPECT_TRUE(RegressionsAgainstBaseline(R"({"precision": 0.1})", base, 0.02).empty());
  EXPECT_THROW(RegressionsAgainstBaseline("{}", "{oops", 0.02, "b.json"), std::invalid_argument);
}

}  // namespace
}  // namespace testbed
