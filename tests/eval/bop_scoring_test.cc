// BOP19 scoring on a small generated dataset (2 scenes x 3 frames x 8 objects).
#include "eval/bop_scoring.h"

#include <gtest/gtest.h>

#include <iostream>

#include "eval_test_util.h"
#include "models/model_io.h"

namespace testbed {
namespace {
namespace fs = std::filesystem;

class Bop19 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(eval_test::TempDir("bop19") / "ds");
    eval_test::GenerateDataset(*root_, 2, 11);
  }
  static void TearDownTestSuite() {
    fs::remove_all(root_->parent_path());
    delete root_;
  }
  static fs::path* root_;
};
fs::path* Bop19::root_ = nullptr;

TEST_F(Bop19, GroundTruthScoresOne) {
  const BopReader reader(*root_);
  const std::vector<PoseEstimate> gt = eval_test::GtEstimates(reader, "test");
  const Bop19Scores s = ScoreBop19(reader, "test", gt);
  std::cout << s.BriefReport() << "\n";
  EXPECT_EQ(s.images, 6);
  EXPECT_GT(s.targets, 20);
  EXPECT_DOUBLE_EQ(s.bop19_average_recall, 1.0);
  EXPECT_DOUBLE_EQ(s.bop19_average_recall_vsd, 1.0);
  EXPECT_DOUBLE_EQ(s.bop19_average_recall_mssd, 1.0);
  EXPECT_DOUBLE_EQ(s.bop19_average_recall_mspd, 1.0);
  EXPECT_EQ(s.recalls_vsd.size(), 100u);
  EXPECT_NEAR(s.average_time_per_image_s, 0.1, 1e-12);
  for (const auto& [obj_id, r] : s.per_object) {
    if (r.targets > 0) {
      EXPECT_DOUBLE_EQ(r.ar, 1.0) << "obj " << obj_id;
    }
  }
  int binned = 0;
  for (const VisibBinRecall& b : s.per_visib_bin) binned += b.recall.targets;
  EXPECT_EQ(binned, s.targets);
  EXPECT_GT(s.seconds_rendering, 0.0);
}

TEST_F(Bop19, DeterministicForAnyThreadCountAndThroughCsv) {
  const BopReader reader(*root_);
  std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
  for (std::size_t i = 0; i < ests.size(); ++i) {  // perturb: mixed outcomes
    ests[i].cam_from_obj.translation().x() += 0.002 * static_cast<double>(i % 9);
    ests[i].cam_from_obj.rotate(Eigen::AngleAxisd(0.03 * (i % 5), Eigen::Vector3d::UnitY()));
  }
  Bop19Options one;
  one.threads = 1;
  Bop19Options two;
  two.threads = 2;
  const Bop19Scores a = ScoreBop19(reader, "test", ests, one);
  const Bop19Scores b = ScoreBop19(reader, "test", ests, two);
  EXPECT_EQ(a.recalls_vsd, b.recalls_vsd);
  EXPECT_EQ(a.recalls_mssd, b.recalls_mssd);
  EXPECT_EQ(a.recalls_mspd, b.recalls_mspd);
  EXPECT_GT(a.bop19_average_recall, 0.1);
  EXPECT_LT(a.bop19_average_recall, 0.99);
  const fs::path csv = root_->parent_path() / "m_ds-test.csv";
  WritePoseResults(ests, csv);
  const Bop19Scores c = ScoreBop19(reader, "test", ReadPoseResults(csv), two);
  EXPECT_NEAR(c.bop19_average_recall, a.bop19_average_recall, 1e-12);
}

TEST_F(Bop19, SymmetryEquivalentPosesScoreAsGroundTruth) {
  const BopReader reader(*root_);
  const auto info = reader.ModelsInfo();
  std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
  int symmetric = 0;
  for (PoseEstimate& e : ests) {
    const std::vector<Eigen::Isometry3d> syms = SymmetryTransformations(info.at(e.obj_id));
    if (syms.size() < 2) continue;
    e.cam_from_obj = e.cam_from_obj * syms[syms.size() > 2 ? syms.size() / 2 + 1 : 1];
    ++symmetric;
  }
  ASSERT_GT(symmetric, 0);
  const Bop19Scores s = ScoreBop19(reader, "test", ests);
  std::cout << s.BriefReport() << "\n";
  EXPECT_DOUBLE_EQ(s.bop19_average_recall_mssd, 1.0);
  EXPECT_DOUBLE_EQ(s.bop19_average_recall_mspd, 1.0);
  EXPECT_GE(s.bop19_average_recall_vsd, 0.98);
}

TEST_F(Bop19, TranslationNoiseGivesTheRecallItImplies) {
  const BopReader reader(*root_);
  const auto info = reader.ModelsInfo();
  for (const double k : {0.175, 0.22}) {
    std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
    for (PoseEstimate& e : ests) e.cam_from_obj.translation().x() += k * info.at(e.obj_id).diameter;
    Bop19Options opt;
    opt.compute_vsd = false;
    const Bop19Scores s = ScoreBop19(reader, "test", ests, opt);
    // Thresholds 0.05..0.5: strictly above k are met.
    const double expected = k < 0.2 ? 0.7 : 0.6;
    EXPECT_NEAR(s.bop19_average_recall_mssd, expected, 1e-12) << "k " << k;
    for (std::size_t i = 0; i < s.recalls_mssd.size(); ++i) {
      EXPECT_EQ(s.recalls_mssd[i], opt.mssd_thresholds[i] > k ? 1.0 : 0.0) << i;
    }
    EXPECT_FALSE(s.has_vsd);
  }
}

TEST_F(Bop19, OnlyTheTopInstCountEstimatesCount) {
  const BopReader reader(*root_);
  const std::vector<PoseEstimate> gt = eval_test::GtEstimates(reader, "test");
  std::vector<PoseEstimate> ests = gt;
  for (PoseEstimate e : gt) {  // a wrong estimate per GT with a lower score
    e.score = 0.5;
    e.cam_from_obj.translation() += Eigen::Vector3d(0.3, 0, 0);
    ests.push_back(e);
  }
  Bop19Options opt;
  opt.compute_vsd = false;
  EXPECT_DOUBLE_EQ(ScoreBop19(reader, "test", ests, opt).bop19_average_recall, 1.0);
  for (std::size_t i = gt.size(); i < ests.size(); ++i) ests[i].score = 2.0;  // now on top
  const Bop19Scores s = ScoreBop19(reader, "test", ests, opt);
  EXPECT_DOUBLE_EQ(s.bop19_average_recall, 0.0);
  EXPECT_EQ(s.estimates_used, s.targets);  // one instance of each object per image
}

TEST_F(Bop19, EmptyResultsScoreZeroWithoutCrashing) {
  const BopReader reader(*root_);
  const Bop19Scores s = ScoreBop19(reader, "test", {});
  EXPECT_EQ(s.bop19_average_recall, 0.0);
  EXPECT_EQ(s.bop19_average_recall_vsd, 0.0);
  EXPECT_GT(s.targets, 0);
  EXPECT_EQ(s.estimates_used, 0);
  EXPECT_EQ(s.average_time_per_image_s, -1.0);
}

TEST_F(Bop19, TargetsComputedWhenTheFileIsMissing) {
  const BopReader reader(*root_);
  const std::vector<PoseEstimate> gt = eval_test::GtEstimates(reader, "test");
  Bop19Options opt;
  opt.compute_vsd = false;
  const Bop19Scores with_file = ScoreBop19(reader, "test", gt, opt);
  opt.targets_file = "no_such_targets.json";
  const Bop19Scores computed = ScoreBop19(reader, "test", gt, opt);
  EXPECT_EQ(computed.targets, with_file.targets);
  EXPECT_DOUBLE_EQ(computed.bop19_average_recall, 1.0);
}

TEST_F(Bop19, InconsistentTimesAndBadOptionsThrow) {
  const BopReader reader(*root_);
  std::vector<PoseEstimate> gt = eval_test::GtEstimates(reader, "test");
  gt[1].time_s = 5.0;  // same image as gt[0], other time
  ASSERT_EQ(gt[0].im_id, gt[1].im_id);
  EXPECT_THROW(ScoreBop19(reader, "test", gt), ResultsError);
  Bop19Options bad;
  bad.mspd_thresholds.clear();
  std::string err;
  EXPECT_FALSE(bad.IsValid(&err));
  EXPECT_EQ(err, "Bop19Options.mspd_thresholds: must not be empty");
  EXPECT_THROW(ScoreBop19(reader, "test", {}, bad), std::invalid_argument);
}

}  // namespace
}  // namespace testbed
