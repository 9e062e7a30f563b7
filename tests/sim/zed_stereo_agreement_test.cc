// zed_2k's fast matcher against the slow reference (issue #15's stereo target), on a
// centred 736 x 414 window of two shop-floor cameras (same fx, shifted principal point),
// the same noisy pairs for both: the sensor file's matcher (MODE_SGBM_3WAY over the
// 1.8-20 m range's disparities, speckle filter) gives a fill rate and a sigma_z within
// 10 % of MODE_HH over 256 disparities from 0 (range gate 0.3-20 m); without the speckle
// filter the fast matcher keeps far more pixels, most of them gross mismatches
// (detectors/workspace/README.md "zed_2k stereo"; full frames: tests/detectors/sharework_stereo_check.cc).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "sim/stereo_matching.h"
#include "tests/test_paths.h"

namespace testbed {
namespace {

struct Figures {
  long surf = 0, valid = 0, n = 0;
  double se = 0;
  double Fill() const { return static_cast<double>(valid) / surf; }
  double SigmaZ() const { return std::sqrt(se / n); }  // over |e| < 0.5 m
};

void Accumulate(const StereoMatchResult& m, double zmin, double zmax, Figures* f) {
  for (int y = 0; y < m.depth_exact.rows; ++y)
    for (int x = 0; x < m.depth_exact.cols; ++x) {
      const float ze = m.depth_exact.at<float>(y, x), zm = m.depth_measured.at<float>(y, x);
      if (!(ze >= zmin && ze <= zmax)) continue;
      ++f->surf;
      if (!(zm > 0)) continue;
      ++f->valid;
      const double e = zm - ze;
      if (std::abs(e) < 0.5) f->se += e * e, ++f->n;
    }
}

TEST(ZedStereoAgreement, FastMatcherFillAndSigmaWithin10PercentOfHh256) {
  const ScenePreset preset = LoadPreset(std::string(TESTBED_SOURCE_DIR) + "/assets/scenes/shopfloor_items.json");
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  Renderer r(lib);
  const SensorPreset zed = LoadSensorPreset("zed_2k");
  ASSERT_TRUE(zed.stereo_matching.has_value());
  const StereoMatchParams fast = *zed.stereo_matching;
  StereoMatchParams ref = fast;  // same noise, P1 / P2, block, uniqueness
  ref.speckle_window_size = 0;   // the old reference had no speckle filter
  ref.mode = StereoMatchParams::Mode::kHh;
  ref.auto_min_disparity = false;
  ref.min_disparity = 0;
  ref.num_disparities = 256;
  StereoMatchParams unfiltered = fast;
  unfiltered.speckle_window_size = 0;
  ASSERT_GT(fast.speckle_window_size, 0);
  Figures fr, ff, fu;
  const Scene scene = GenerateScene(preset, lib, SceneSeed(3, 0));  // tuning seed
  r.SetScene(SceneAtFrame(scene, 0));
  for (int c = 0; c < 2; ++c) {
    CameraSpec cam = scene.cameras[c];
    const int w = 736, h = 414;
    cam.intrinsics.cx -= (cam.intrinsics.width - w) / 2;
    cam.intrinsics.cy -= (cam.intrinsics.height - h) / 2;
    cam.intrinsics.width = w;
    cam.intrinsics.height = h;
    cam.min_depth_m = 0.3;
    cam.max_depth_m = 20;
    Accumulate(RenderAndMatchStereo(r, cam, 0.12, ref, 1, c), zed.min_depth_m, zed.max_depth_m, &fr);
    cam.min_depth_m = zed.min_depth_m;
    cam.max_depth_m = zed.max_depth_m;
    Accumulate(RenderAndMatchStereo(r, cam, 0.12, fast, 1, c), zed.min_depth_m, zed.max_depth_m, &ff);
    Accumulate(RenderAndMatchStereo(r, cam, 0.12, unfiltered, 1, c), zed.min_depth_m, zed.max_depth_m, &fu);
  }
  std::printf("hh256: fill %.4f sigma_z %.4f m; zed_2k: fill %.4f sigma_z %.4f m; without speckle filter: "
              "fill %.4f sigma_z %.4f m\n", fr.Fill(), fr.SigmaZ(), ff.Fill(), ff.SigmaZ(), fu.Fill(), fu.SigmaZ());
  ASSERT_GT(fr.surf, 100000);
  EXPECT_NEAR(ff.Fill() / fr.Fill(), 1.0, 0.10);
  EXPECT_NEAR(ff.SigmaZ() / fr.SigmaZ(), 1.0, 0.10);
  // The cause of the old disagreement: the bounded search keeps isolated mismatches.
  EXPECT_GT(fu.Fill(), 1.2 * fr.Fill());
  EXPECT_GT(fu.SigmaZ(), ff.SigmaZ());
}

}  // namespace
}  // namespace testbed
