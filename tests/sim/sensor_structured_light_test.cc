// Structured light (kinect_v1): noise against the model, disparity lattice, projector
// shadow geometry, determinism, effect-stream independence, thread invariance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "sim/sensor.h"
#include "sim/sensor_internal.h"
#include "tests/sim/sensor_test_util.h"

namespace testbed {
namespace {

using sensor_test::BoxLibrary;
using sensor_test::BoxScene;
using sensor_test::PlaneResidualStd;
using sensor_test::PlaneScene;

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

TEST(SensorStructuredLight, PlaneNoiseMatchesModel) {
  ModelLibrary lib;
  Renderer r(lib);
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  SensorSimulator sim(r, p);
  for (double z : {1.0, 2.0, 3.0}) {
    Scene s = PlaneScene(z);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 7, 0);
    int n = 0;
    const double sd = PlaneResidualStd(f.frame.image.depth, 120, 90, 520, 390, &n);
    const double model = ExpectedStructuredLightSigma(p.structured_light, 580.0, z);
    EXPECT_GT(n, 100000) << z;
    EXPECT_NEAR(sd, model, 0.2 * model) << "z " << z << " measured " << sd << " model " << model;
    std::printf("kinect_v1 plane z=%.1f m: std %.2f mm, model %.2f mm, valid %d\n", z,
                sd * 1e3, model * 1e3, n);
  }
}

TEST(SensorStructuredLight, DepthOnEighthPixelLattice) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("kinect_v1"));
  Scene s = PlaneScene(1.7);
  s.cameras[0].world_from_cam = LookAt({0, -1.2, 1.4}, {0, 0.3, 0}, Eigen::Vector3d::UnitZ());
  r.SetScene(s);
  const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 3, 0);
  const double fb = 580.0 * 0.075;
  int n = 0, off = 0;
  for (int y = 0; y < f.frame.image.depth.rows; ++y)
    for (int x = 0; x < f.frame.image.depth.cols; ++x) {
      const float z = f.frame.image.depth.at<float>(y, x);
      if (!(z > 0)) continue;
      ++n;
      const double k = 8.0 * fb / z;
      if (std::fabs(k - std::round(k)) > 2e-3) ++off;
    }
  EXPECT_GT(n, 50000);
  EXPECT_EQ(off, 0);
}

// Per-row count of kProjectorShadow pixels left of the image centre, median over the
// rows across the middle of the box (its top spans v in [152.5, 326.5]).
int MedianShadowBand(const SensorFrame& f, int* right_max) {
  std::vector<int> left;
  *right_max = 0;
  for (int y = 190; y < 290; ++y) {
    int l = 0, rr = 0;
    for (int x = 100; x < 540; ++x) {
      if (f.invalid_reason.at<std::uint8_t>(y, x) !=
          static_cast<std::uint8_t>(DepthInvalid::kProjectorShadow)) continue;
      (x < 320 ? l : rr)++;
    }
    left.push_back(l);
    *right_max = std::max(*right_max, rr);
  }
  std::nth_element(left.begin(), left.begin() + left.size() / 2, left.end());
  return left[left.size() / 2];
}

TEST(SensorStructuredLight, BoxShadowMatchesBaselineGeometry) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  const Scene s = BoxScene(1.3, 0.3f);  // box top at 1.0 m, wall at 1.3 m
  r.SetScene(s);
  const double expected = 580.0 * 0.075 * (1.0 / 1.0 - 1.0 / 1.3);  // 10.04 px
  // The cast shadow alone (no resampling / window filter moving pixels around).
  SensorPreset geo = LoadSensorPreset("kinect_v1");
  geo.effects.lateral_noise = false;
  geo.effects.window_filter = false;
  const SensorFrame g = SensorSimulator(r, geo).Capture(s.cameras[0], RenderOptions{}, 11, 0);
  int right = 0;
  const int med_geo = MedianShadowBand(g, &right);
  EXPECT_NEAR(med_geo, expected, 2.0);
  EXPECT_EQ(right, 0);  // the projector (at +x) sees the right side of the box
  // The whole pipeline: the band moves by the shift and the window filter, little.
  const SensorFrame f =
      SensorSimulator(r, LoadSensorPreset("kinect_v1")).Capture(s.cameras[0], RenderOptions{}, 11, 0);
  const int med = MedianShadowBand(f, &right);
  std::printf("shadow band: %d px (geometry only), %d px (full pipeline), expected %.2f px; %s\n",
              med_geo, med, expected, sensor_test::ReasonCounts(f.invalid_reason).c_str());
  EXPECT_NEAR(med, expected, 3.0);
  EXPECT_LE(right, 1);
  // The band is where the exact render has valid depth on the wall (a shadow, not a hole).
  EXPECT_NEAR(f.depth_exact.at<float>(240, 227), 1.3f, 1e-3);
  EXPECT_EQ(f.frame.image.depth.at<float>(240, 227), 0.0f);
}

TEST(SensorStructuredLight, SeedsAndThreads) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("kinect_v1"));
  const Scene s = BoxScene(1.5, 0.3f);
  r.SetScene(s);
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const SensorFrame a = sim.Capture(s.cameras[0], one, 5, 2);
  const SensorFrame b = sim.Capture(s.cameras[0], two, 5, 2);
  const SensorFrame c = sim.Capture(s.cameras[0], two, 6, 2);
  const SensorFrame d = sim.Capture(s.cameras[0], two, 5, 3);
  EXPECT_TRUE(SameBytes(a.frame.image.depth, b.frame.image.depth));
  EXPECT_TRUE(SameBytes(a.invalid_reason, b.invalid_reason));
  EXPECT_TRUE(SameBytes(a.frame.image.color, b.frame.image.color));
  EXPECT_FALSE(SameBytes(a.frame.image.depth, c.frame.image.depth));
  EXPECT_FALSE(SameBytes(a.frame.image.depth, d.frame.image.depth));
  // Ground truth comes from the exact render.
  RenderOptions exact_opt = one;
  exact_opt.normals = true;
  const Frame exact = r.Render(sim.EffectiveCamera(s.cameras[0]), exact_opt);
  ASSERT_EQ(exact.gt.instances.size(), a.frame.gt.instances.size());
  EXPECT_EQ(exact.gt.instances[0].px_count_visib, a.frame.gt.instances[0].px_count_visib);
  EXPECT_TRUE(SameBytes(exact.image.depth, a.depth_exact));
}

TEST(SensorStructuredLight, GrazingSwitchLeavesOtherPixelsUnchanged) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorPreset on = LoadSensorPreset("kinect_v1");
  on.effects.window_filter = false;  // the filter couples neighbours by design
  SensorPreset off = on;
  off.effects.grazing_dropout = false;
  Scene s = PlaneScene(1.0);
  // Oblique view: angles up to ~80 deg at the top of the image.
  s.cameras[0].world_from_cam = LookAt({0, -2.4, 0.9}, {0, 0, 0}, Eigen::Vector3d::UnitZ());
  r.SetScene(s);
  const SensorFrame a = SensorSimulator(r, on).Capture(s.cameras[0], RenderOptions{}, 9, 0);
  const SensorFrame b = SensorSimulator(r, off).Capture(s.cameras[0], RenderOptions{}, 9, 0);
  int dropped = 0, both = 0, differ = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const float za = a.frame.image.depth.at<float>(y, x), zb = b.frame.image.depth.at<float>(y, x);
      if (a.invalid_reason.at<std::uint8_t>(y, x) == static_cast<std::uint8_t>(DepthInvalid::kGrazingAngle)) ++dropped;
      if (za > 0 && zb > 0) {
        ++both;
        differ += za != zb;
      }
    }
  EXPECT_GT(dropped, 100);
  EXPECT_GT(both, 50000);
  EXPECT_EQ(differ, 0);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x)
      EXPECT_NE(b.invalid_reason.at<std::uint8_t>(y, x),
                static_cast<std::uint8_t>(DepthInvalid::kGrazingAngle));
}

TEST(SensorStructuredLight, ReasonMapConsistentWithDepth) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("kinect_v1"));
  Scene s = BoxScene(1.3, 0.3f);
  s.support.size_x = s.support.size_y = 1.0;  // the plane ends inside the image: no surface
  r.SetScene(s);
  const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 1, 0);
  std::array<int, kNumDepthInvalid> counts{};
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const int code = f.invalid_reason.at<std::uint8_t>(y, x);
      ASSERT_LT(code, kNumDepthInvalid);
      ++counts[code];
      EXPECT_EQ(code == 0, f.frame.image.depth.at<float>(y, x) > 0) << x << "," << y;
    }
  EXPECT_GT(counts[static_cast<int>(DepthInvalid::kNoSurface)], 1000);
  EXPECT_GT(counts[static_cast<int>(DepthInvalid::kProjectorShadow)], 500);
  EXPECT_GT(counts[0], 100000);
}

// The window filter's inlier count over the window's dot lists (the fast path) gives the
// same bytes as the scan of every window pixel it replaced, on scenes with depth edges,
// projector shadows, a grazing plane and a concave corner, over several seeds and both
// thread counts; and the filter does reject centres there (edge_filter pixels).
TEST(SensorStructuredLight, DotListWindowFilterMatchesFullScan) {
  struct Case {
    ModelLibrary lib;
    Scene scene;
  };
  std::vector<Case> cases;
  cases.push_back({BoxLibrary(0.3f), BoxScene(1.3, 0.3f)});
  cases.push_back({ModelLibrary{}, sensor_test::TiltedPlaneScene(1.5, 72.0)});
  cases.push_back({sensor_test::CornerLibrary(), sensor_test::CornerScene()});
  cases[2].scene.cameras = {sensor_test::CornerCamera()};
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  int n_edge_filter = 0;
  for (const Case& c : cases) {
    Renderer r(c.lib);
    r.SetScene(c.scene);
    const SensorSimulator sim(r, p);
    // Two seeds (1 and 2 threads) on the box, one on the others.
    const std::vector<int> seeds = &c == &cases[0] ? std::vector<int>{1, 2} : std::vector<int>{2};
    for (int seed : seeds) {
      RenderOptions o;
      o.threads = seed;
      sensor_internal::SetReferenceWindowFilter(true);
      const SensorFrame ref = sim.Capture(c.scene.cameras[0], o, seed, 0);
      sensor_internal::SetReferenceWindowFilter(false);
      const SensorFrame fast = sim.Capture(c.scene.cameras[0], o, seed, 0);
      EXPECT_TRUE(SameBytes(ref.frame.image.depth, fast.frame.image.depth)) << c.scene.name << " " << seed;
      EXPECT_TRUE(SameBytes(ref.invalid_reason, fast.invalid_reason)) << c.scene.name << " " << seed;
      EXPECT_TRUE(SameBytes(ref.disparity_measured, fast.disparity_measured)) << c.scene.name;
      n_edge_filter += cv::countNonZero(fast.invalid_reason ==
                                        static_cast<int>(DepthInvalid::kEdgeFilter));
    }
  }
  EXPECT_GT(n_edge_filter, 100);
}

}  // namespace
}  // namespace testbed
