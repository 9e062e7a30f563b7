// Time of flight (azure_kinect_nfov): random error at 1-3 m within the 17 mm spec,
// flying (mixed) pixels only at depth edges, edge filter, determinism; one-bounce multipath
// biases depth in a concave corner and not on a lone plane.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "sim/sensor.h"
#include "tests/sim/sensor_test_util.h"

namespace testbed {
namespace {

using sensor_test::BoxLibrary;
using sensor_test::BoxScene;
using sensor_test::CornerCamera;
using sensor_test::CornerLibrary;
using sensor_test::CornerScene;
using sensor_test::HalfRes;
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

// Multipath on minus off, tap noise off (so the difference is the indirect light alone),
// over pixels valid in both: mean, share of positive differences, max |difference|, and
// how many pixels the ambiguity test removed.
struct MultipathDiff {
  double mean = 0, positive = 0, max_abs = 0;
  int n = 0, ambiguous = 0;
};
MultipathDiff MultipathEffect(const Renderer& r, const CameraSpec& cam, SensorPreset p) {
  p.effects.tof_noise = false;
  p.tof.edge_filter = false;
  p.tof.multipath = false;
  const SensorFrame off = SensorSimulator(r, p).Capture(cam, RenderOptions{}, 3, 0);
  p.tof.multipath = true;
  const SensorFrame on = SensorSimulator(r, p).Capture(cam, RenderOptions{}, 3, 0);
  MultipathDiff d;
  double sum = 0;
  int pos = 0;
  for (int y = 0; y < on.frame.image.depth.rows; ++y)
    for (int x = 0; x < on.frame.image.depth.cols; ++x) {
      d.ambiguous += on.invalid_reason.at<std::uint8_t>(y, x) ==
                     static_cast<std::uint8_t>(DepthInvalid::kMultipath);
      const float a = on.frame.image.depth.at<float>(y, x), b = off.frame.image.depth.at<float>(y, x);
      if (!(a > 0 && b > 0)) continue;
      sum += a - b;
      pos += a > b;
      d.max_abs = std::max(d.max_abs, static_cast<double>(std::fabs(a - b)));
      ++d.n;
    }
  d.mean = d.n ? sum / d.n : 0;
  d.positive = d.n ? static_cast<double>(pos) / d.n : 0;
  return d;
}

TEST(SensorTof, MultipathBiasesConcaveCornerNotLonePlane) {
  const SensorPreset p = HalfRes(LoadSensorPreset("azure_kinect_nfov"));
  EXPECT_FALSE(p.tof.multipath);  // off in the preset (SENSORS.md: [design])
  // The corner, seen from 1.7 m along its bisector.
  ModelLibrary lib = CornerLibrary();
  Renderer r(lib);
  const CameraSpec cam = CornerCamera();
  r.SetScene(CornerScene());
  const MultipathDiff c = MultipathEffect(r, cam, p);
  std::printf("corner: mean bias %.2f mm, %.1f %% positive, max %.2f mm, %d px, ambiguous %d\n",
              c.mean * 1e3, 100 * c.positive, c.max_abs * 1e3, c.n, c.ambiguous);
  EXPECT_GT(c.n, 25000);
  EXPECT_GT(c.mean, 0.003);       // longer indirect paths: farther
  EXPECT_GT(c.positive, 0.95);
  EXPECT_LT(c.mean, 0.10);
  // A lone plane seen head-on: no surface lights another (cos = 0 within the plane).
  ModelLibrary none;
  Renderer rp(none);
  const Scene plane = PlaneScene(2.0, 0.8f);
  rp.SetScene(plane);
  const MultipathDiff f = MultipathEffect(rp, plane.cameras[0], p);
  std::printf("plane: mean bias %.4f mm, max %.4f mm, %d px, ambiguous %d\n", f.mean * 1e3,
              f.max_abs * 1e3, f.n, f.ambiguous);
  EXPECT_GT(f.n, 75000);
  EXPECT_LT(f.max_abs, 1e-4);
  EXPECT_EQ(f.ambiguous, 0);
}

TEST(SensorTof, MultipathAmbiguityAndStreams) {
  // A tight threshold marks the corner pixels ambiguous; with the default one the
  // corner keeps most of its pixels. Switching multipath on leaves the tap noise stream
  // as it was: on a lone plane (no indirect light) the noisy depths are identical.
  ModelLibrary lib = CornerLibrary();
  Renderer r(lib);
  const CameraSpec cam = CornerCamera();  // everything within 10 m: max_depth_m is moot
  r.SetScene(CornerScene());
  SensorPreset p = HalfRes(LoadSensorPreset("azure_kinect_nfov"));
  p.tof.multipath = true;
  p.tof.multipath_grid = 4;
  const SensorFrame def = SensorSimulator(r, p).Capture(cam, RenderOptions{}, 1, 0);
  p.tof.multipath_ambiguous_ratio = 0.02;
  const SensorFrame tight = SensorSimulator(r, p).Capture(cam, RenderOptions{}, 1, 0);
  const int amb_def = cv::countNonZero(def.invalid_reason == static_cast<int>(DepthInvalid::kMultipath));
  const int amb_tight = cv::countNonZero(tight.invalid_reason == static_cast<int>(DepthInvalid::kMultipath));
  std::printf("ambiguous pixels: %d (ratio 0.3), %d (ratio 0.02)\n", amb_def, amb_tight);
  EXPECT_GT(amb_tight, amb_def + 2500);
  EXPECT_LT(amb_def, 320 * 288 / 4);
  EXPECT_EQ(std::string(DepthInvalidName(DepthInvalid::kMultipath)), "multipath");

  ModelLibrary none;
  Renderer rp(none);
  const Scene plane = PlaneScene(1.5, 0.8f);
  rp.SetScene(plane);
  SensorPreset q = HalfRes(LoadSensorPreset("azure_kinect_nfov"));
  const SensorFrame a = SensorSimulator(rp, q).Capture(plane.cameras[0], RenderOptions{}, 8, 0);
  q.tof.multipath = true;
  q.tof.multipath_grid = 2;
  const SensorFrame b = SensorSimulator(rp, q).Capture(plane.cameras[0], RenderOptions{}, 8, 0);
  EXPECT_LT(cv::norm(a.frame.image.depth, b.frame.image.depth, cv::NORM_INF), 1e-4);
  EXPECT_GT(cv::countNonZero(a.frame.image.depth > 0), 75000);
}

}  // namespace
}  // namespace testbed
