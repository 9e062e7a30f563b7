// Cheap stereo (realsense_d435): sigma grows as z^2 and matches z^2 sigma_d / (f b) with
// the 1/8-px quantisation, exact disparity written beside, seeds.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/sensor.h"
#include "tests/sim/sensor_test_util.h"

namespace testbed {
namespace {

using sensor_test::PlaneResidualStd;
using sensor_test::PlaneScene;

TEST(SensorStereoCheap, SigmaGrowsAsZSquared) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorPreset p = LoadSensorPreset("realsense_d435");
  ASSERT_FALSE(p.faithful);
  SensorSimulator sim(r, p);
  const double fb = 650.0 * 0.05;
  const double sd_eff = std::sqrt(0.08 * 0.08 + 0.125 * 0.125 / 12);
  double s1 = 0;
  for (double z : {1.0, 2.0, 3.0}) {
    Scene s = PlaneScene(z);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 8, 0);
    const double sd = PlaneResidualStd(f.frame.image.depth, 340, 160, 940, 560);
    const double model = z * z * sd_eff / fb;
    std::printf("realsense_d435 cheap z=%.1f m: std %.2f mm, model %.2f mm\n", z, sd * 1e3,
                model * 1e3);
    EXPECT_NEAR(sd, model, 0.2 * model);
    if (z == 1.0) s1 = sd;
    else EXPECT_NEAR(sd / s1, z * z, 0.2 * z * z);
    // Exact disparity beside the measured one.
    EXPECT_NEAR(f.disparity_exact.at<float>(360, 640), fb / z, 1e-3);
    EXPECT_NEAR(f.depth_exact.at<float>(360, 640), z, 1e-4);
    const float d = f.disparity_measured.at<float>(360, 640);
    EXPECT_NEAR(d * 8, std::round(d * 8), 1e-3);
  }
}

TEST(SensorStereoCheap, Seeds) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("realsense_d435"));
  Scene s = PlaneScene(2.0);
  r.SetScene(s);
  const SensorFrame a = sim.Capture(s.cameras[0], RenderOptions{}, 1, 0);
  const SensorFrame b = sim.Capture(s.cameras[0], RenderOptions{}, 1, 0);
  const SensorFrame c = sim.Capture(s.cameras[0], RenderOptions{}, 2, 0);
  EXPECT_EQ(cv::norm(a.frame.image.depth, b.frame.image.depth, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.frame.image.depth, c.frame.image.depth, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace testbed
