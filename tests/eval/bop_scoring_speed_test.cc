// Speed of BOP19 scoring with VSD: ~50 images x 8 objects, 2 threads; prints the time,
// the share spent rendering, and the extrapolation to 1000 images x 10 objects.
#include <gtest/gtest.h>

#include <iostream>

#include "eval/bop_scoring.h"
#include "eval_test_util.h"

namespace testbed {
namespace {

TEST(Bop19Speed, FiftyImagesEightObjectsWithVsd) {
  const auto root = eval_test::TempDir("speed") / "ds";
  eval_test::GenerateDataset(root, 17, 5);  // 17 scenes x 3 frames = 51 images
  const BopReader reader(root);
  std::vector<PoseEstimate> ests = eval_test::GtEstimates(reader, "test");
  for (std::size_t i = 0; i < ests.size(); ++i) {  // off the GT so every error is computed
    ests[i].cam_from_obj.translation().x() += 0.003 * static_cast<double>(i % 7);
    ests[i].cam_from_obj.rotate(Eigen::AngleAxisd(0.02 * (i % 4), Eigen::Vector3d::UnitX()));
  }
  Bop19Options opt;
  opt.threads = 2;
  const Bop19Scores s = ScoreBop19(reader, "test", ests, opt);
  std::cout << s.BriefReport() << "\n";
  const double per_pair = s.seconds_total / std::max(1, s.error_pairs);
  const double share = s.seconds_work > 0 ? s.seconds_rendering / s.seconds_work : 0;
  std::cout << "images " << s.images << ", error pairs " << s.error_pairs << ": "
            << s.seconds_total << " s wall on 2 threads, rendering " << 100 * share
            << " % of the work; estimate for 1000 images x 10 objects: "
            << per_pair * 10000 << " s\n";
  EXPECT_EQ(s.images, 51);
  EXPECT_GT(s.bop19_average_recall, 0.0);
  std::filesystem::remove_all(root.parent_path());
}

}  // namespace
}  // namespace testbed
