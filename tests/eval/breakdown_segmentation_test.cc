// Segmentation confusion and classification accuracy (paper 004) wired into
// ComputeMeasures / SCORES.json: present only when 2D detections carry masks.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eval/bop_scoring.h"
#include "eval/measures.h"
#include "tests/eval/eval_test_util.h"

namespace testbed {
namespace {

TEST(BreakdownSegmentation, MasksGiveConfusionAndClassification) {
  const auto root = eval_test::TempDir("segmentation");
  eval_test::GenerateDataset(root, 1, 5);
  const BopReader reader(root);
  const BopScene scene = reader.LoadScene("test", 0);
  std::vector<Detection2d> dets;
  for (const auto& [im_id, img] : scene.images) {
    for (const BopGt& g : img.gts) {
      if (g.visib_fract < 0.1) continue;
      Detection2d d;
      d.scene_id = 0;
      d.image_id = im_id;
      d.category_id = g.obj_id;
      d.score = 1;
      d.bbox = {double(g.bbox_visib[0]), double(g.bbox_visib[1]), g.bbox_visib[2] + 1.0, g.bbox_visib[3] + 1.0};
      d.has_segmentation = true;
      d.segmentation = EncodeRle(reader.LoadMaskVisib(scene, im_id, g.gt_id));
      dets.push_back(d);
    }
  }
  ASSERT_GE(dets.size(), 3u);
  const std::vector<PoseEstimate> none;
  MeasureScores m = ComputeMeasures(reader, "test", none, &dets);
  ASSERT_TRUE(m.segmentation.has_value());
  ASSERT_TRUE(m.classification.has_value());
  const int v = m.valid_gts;
  ASSERT_GT(v, 2);
  EXPECT_EQ(m.segmentation->tp, v);
  EXPECT_EQ(m.segmentation->fn, 0);
  EXPECT_EQ(m.segmentation->fp, 0);
  EXPECT_DOUBLE_EQ(m.classification->mean_class_accuracy, 1.0);

  // Drop one segment (FN), relabel another (wrong class), add a 4 x 4 segment in a corner
  // (no item: FP). TP v - 1, FN 1, FP 1 -> accuracy (v - 1) / (v + 1); of the v - 1
  // segmented items one is misclassified.
  const int wrong_true = dets[1].category_id;
  dets[1].category_id = 999;
  dets.erase(dets.begin());
  {
    cv::Mat mask = cv::Mat::zeros(reader.LoadMaskVisib(scene, dets[0].image_id, 0).size(), CV_8U);
    mask(cv::Rect(0, 0, 4, 4)).setTo(255);
    Detection2d fp = dets[0];
    fp.category_id = 1;
    fp.bbox = {0, 0, 4, 4};
    fp.segmentation = EncodeRle(mask);
    dets.push_back(fp);
  }
  m = ComputeMeasures(reader, "test", none, &dets);
  EXPECT_EQ(m.segmentation->tp, v - 1);
  EXPECT_EQ(m.segmentation->fn, 1);
  EXPECT_EQ(m.segmentation->fp, 1);
  EXPECT_DOUBLE_EQ(m.segmentation->Accuracy(), double(v - 1) / (v + 1));
  EXPECT_NEAR(m.classification->overall_accuracy, double(v - 2) / (v - 1), 1e-12);
  EXPECT_EQ(m.classification->confusion.at(wrong_true).at(999), 1);
  EXPECT_EQ(m.classification->per_class.at(wrong_true).correct,
            m.classification->per_class.at(wrong_true).samples - 1);

  Bop19Scores bop;
  const nlohmann::json j = nlohmann::json::parse(FormatScoresJson(bop, m));
  EXPECT_DOUBLE_EQ(j.at("segmentation_accuracy").get<double>(), double(v - 1) / (v + 1));
  EXPECT_TRUE(j.contains("classification_accuracy"));
  EXPECT_EQ(j.at("segmentation").at("fn").get<int>(), 1);

  // Boxes without masks, or no boxes: absent, not zero.
  for (Detection2d& d : dets) d.has_segmentation = false;
  m = ComputeMeasures(reader, "test", none, &dets);
  EXPECT_FALSE(m.segmentation.has_value());
  const nlohmann::json j2 = nlohmann::json::parse(FormatScoresJson(bop, m));
  EXPECT_FALSE(j2.contains("segmentation_accuracy"));
  EXPECT_FALSE(j2.contains("classification_accuracy"));
  EXPECT_FALSE(ComputeMeasures(reader, "test", none, nullptr).classification.has_value());
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace testbed
