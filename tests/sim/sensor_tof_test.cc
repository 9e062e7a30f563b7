// Time of flight (azure_kinect_nfov): random error at 1-3 m within the 17 mm spec,
// flying (mixed) pixels only at depth edges, edge filter, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/sensor.h"
#include "tests/sim/sensor_test_util.h"

namespace testbed {
namespace {

using sensor_test::BoxLibrary;
using sensor_test::BoxScene;
using sensor_test::PlaneResidualStd;
using sensor_test::PlaneScene;

TEST(SensorTof, SigmaWithinSpecAt1To3m) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("azure_kinect_nfov"));
  double prev = 0;
  for (double z : {1.0, 2.0, 3.0}) {
    Scene s = PlaneScene(z, 0.5f);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 4, 0);
    int n = 0;
    const double sd = PlaneResidualStd(f.frame.image.depth, 220, 188, 420, 388, &n);
    std::printf("azure_kinect_nfov plane z=%.1f m: std %.2f mm (%d px) %s\n", z, sd * 1e3, n,
                sensor_test::ReasonCounts(f.invalid_reason).c_str());
    EXPECT_GT(n, 30000);
    EXPECT_GT(sd, 0.0005);
    EXPECT_LE(sd, 0.017);
    EXPECT_GT(sd, prev);  // grows with distance (amplitude ~ 1 / r^2)
    prev = sd;
    // Systematic error: mean within 11 mm + 0.1 % of the distance.
    double sum = 0;
    int m = 0;
    for (int y = 268; y < 308; ++y)
      for (int x = 300; x < 340; ++x)
        if (f.frame.image.depth.at<float>(y, x) > 0) {
          sum += f.frame.image.depth.at<float>(y, x) - f.depth_exact.at<float>(y, x);
          ++m;
        }
    EXPECT_LT(std::fabs(sum / m), 0.011 + 0.001 * z);
  }
}

TEST(SensorTof, MixedPixelsOnlyAtDepthEdges) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  SensorPreset p = LoadSensorPreset("azure_kinect_nfov");
  p.tof.edge_filter = false;
  Scene s = BoxScene(1.3, 0.3f);
  // Turned 20 deg so its edges cross pixels (axis-aligned edges fall on pixel borders).
  s.instances[0].world_from_obj.linear() =
      Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r.SetScene(s);
  const SensorFrame f = SensorSimulator(r, p).Capture(s.cameras[0], RenderOptions{}, 2, 0);
  const cv::Mat& z = f.frame.image.depth;
  const cv::Mat& ze = f.depth_exact;
  int mixed = 0, mixed_off_edge = 0;
  for (int y = 1; y + 1 < z.rows; ++y)
    for (int x = 1; x + 1 < z.cols; ++x) {
      const float v = z.at<float>(y, x);
      if (!(v > 0)) continue;
      float lo = 1e9f, hi = 0;
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) {
          const float e = ze.at<float>(y + j, x + i);
          if (e > 0) { lo = std::min(lo, e); hi = std::max(hi, e); }
        }
      const float own = ze.at<float>(y, x);
      if (std::fabs(v - own) < 0.05f) continue;  // on its own surface
      ++mixed;
      if (!(hi - lo > 0.1f)) ++mixed_off_edge;
    }
  std::printf("tof mixed pixels: %d (off edges: %d) %s\n", mixed, mixed_off_edge,
              sensor_test::ReasonCounts(f.invalid_reason).c_str());
  EXPECT_GT(mixed, 50);
  EXPECT_EQ(mixed_off_edge, 0);

  // The edge filter removes them (reason kEdgeFilter).
  p.tof.edge_filter = true;
  const SensorFrame g = SensorSimulator(r, p).Capture(s.cameras[0], RenderOptions{}, 2, 0);
  int left = 0, edge = 0;
  for (int y = 1; y + 1 < z.rows; ++y)
    for (int x = 1; x + 1 < z.cols; ++x) {
      edge += g.invalid_reason.at<std::uint8_t>(y, x) == static_cast<std::uint8_t>(DepthInvalid::kEdgeFilter);
      const float v = g.frame.image.depth.at<float>(y, x);
      if (v > 0 && std::fabs(v - ze.at<float>(y, x)) >= 0.05f) ++left;
    }
  EXPECT_GT(edge, mixed / 2);
  EXPECT_LT(left, mixed / 4 + 1);
}

TEST(SensorTof, DarkSurfaceBelowAmplitudeThreshold) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("azure_kinect_nfov"));
  Scene s = PlaneScene(3.0, 0.05f);  // albedo 0.05^2.2 ~ 0.0014
  r.SetScene(s);
  const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 4, 0);
  EXPECT_EQ(f.invalid_reason.at<std::uint8_t>(288, 320),
            static_cast<std::uint8_t>(DepthInvalid::kDarkOrSpecular));
  EXPECT_EQ(f.frame.image.depth.at<float>(288, 320), 0.0f);
}

}  // namespace
}  // namespace testbed
