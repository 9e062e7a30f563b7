// Clutter as paper 000 measures it: the fraction of Canny edge pixels not on targets.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/renderer.h"
#include "sim/scene_stats.h"

namespace testbed {
namespace {

TEST(SceneStats, ClutterCountsEdgesOffTargets) {
  const ClutterOptions opt;
  for (int k = 0; k <= 3; ++k) {
    cv::Mat img(200, 400, CV_8UC3, cv::Scalar(0, 0, 0));
    cv::Mat mask = cv::Mat::zeros(img.size(), CV_8U);
    cv::rectangle(img, cv::Rect(20, 60, 60, 60), cv::Scalar(255, 255, 255), cv::FILLED);
    cv::rectangle(mask, cv::Rect(20, 60, 60, 60), cv::Scalar(255), cv::FILLED);
    // k distractor squares of the same size: clutter k / (k + 1).
    for (int d = 0; d < k; ++d)
      cv::rectangle(img, cv::Rect(110 + 95 * d, 60, 60, 60), cv::Scalar(200, 220, 240), cv::FILLED);
    const ClutterResult r = ClutterFraction(img, mask, opt);
    EXPECT_GT(r.edge_pixels, 200);
    EXPECT_NEAR(r.fraction, k / (k + 1.0), 0.03) << k;
  }
  // No edges: 0, not NaN.
  const cv::Mat flat(50, 50, CV_8UC3, cv::Scalar(90, 90, 90));
  EXPECT_EQ(ClutterFraction(flat, cv::Mat::zeros(flat.size(), CV_8U), opt).fraction, 0.0);
  // Bad input names the problem.
  EXPECT_THROW(ClutterFraction(flat, cv::Mat::zeros(10, 10, CV_8U), opt), std::invalid_argument);
  ClutterOptions bad;
  bad.canny_aperture = 4;
  std::string error;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("canny_aperture"), std::string::npos);
}

TEST(SceneStats, RenderedDistractorsRaiseClutter) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  auto preset_with = [](int distractors) {
    return ParsePreset(R"({"name": "clutter", "generator": "tabletop", "objects": [7], "num_objects": 1,
      "distractors": [1, 2, 3, 4, 5, 6], "num_distractors": )" + std::to_string(distractors) + R"(,
      "support": {"texture": "plain"}, "placement_area": {"size_x": 0.8, "size_y": 0.6}, "min_gap": 0.005,
      "camera": {"intrinsics": {"width": 320, "height": 240, "fx": 260, "fy": 260, "cx": 159.5, "cy": 119.5},
                 "distance": 0.9, "elevation_deg": 60}})", "clutter.json");
  };
  Renderer renderer(lib);
  double mean[2] = {0, 0};
  for (int c = 0; c < 2; ++c) {
    const ScenePreset p = preset_with(c == 0 ? 0 : 6);
    for (std::uint64_t seed = 0; seed < 4; ++seed) {
      const Scene s = GenerateScene(p, lib, seed);
      renderer.SetScene(s);
      const Frame f = renderer.Render(s.cameras[0], RenderOptions{});
      const FrameStats fs = ComputeFrameStats(f, s, ClutterOptions{});
      ASSERT_TRUE(fs.has_clutter);
      EXPECT_EQ(fs.targets, 1);
      EXPECT_EQ(fs.distractors, c == 0 ? 0 : 6);
      ASSERT_EQ(fs.target_stats.size(), 1u);
      EXPECT_GT(fs.target_stats[0].distance_m, 0.5);
      EXPECT_NEAR(fs.camera_distance_m, 0.9, 1e-9);
      EXPECT_NEAR(fs.camera_elevation_deg, 60, 1e-9);
      mean[c] += fs.clutter.fraction / 4;
    }
  }
  // Textured distractors add many edges that are not the target's.
  EXPECT_LT(mean[0], 0.35);
  EXPECT_GT(mean[1], mean[0] + 0.3);
}

}  // namespace
}  // namespace testbed
