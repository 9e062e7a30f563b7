// Not built by CMake (no *_test.cc): the zed_2k before/after measurement of the README.
// Build from the build folder:
//   g++ -O2 -std=c++17 -I.. -I/usr/include/eigen3 -I/usr/include/opencv4 -I/usr/include/bullet \
//     ../tests/detectors/sharework_stereo_check.cc -o stereo_check sim/libtestbed_sim.a scenes/libtestbed_scenes.a \
//     models/libtestbed_models.a core/libtestbed_core.a -lopencv_core -lopencv_imgproc -lopencv_calib3d \
//     -lopencv_imgcodecs -lembree3 -ltbb -lassimp -lcrypto -lpthread -ltinygltf -lBulletDynamics -lBulletCollision -lLinearMath -lpng -ljpeg -lz
//   ./stereo_check ../assets/scenes/shopfloor_items.json [hh]
// Before/after of zed_2k faithful stereo on shop-floor frames: time, fill rate, sigma_z.
// Variant "zed_2k": the sensor file's own matcher (assets/sensors/zed_2k.json: MODE_SGBM_3WAY,
// P1/P2, image noise, disparities from its 1.8-20 m range); with "hh" also the old
// MODE_HH over 256 disparities (min depth 0.3 m) on the same noisy pairs.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <vector>
#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include <string>
#include "sim/stereo_matching.h"
#include "scenes/props.h"
using namespace testbed;
int main(int argc, char** argv) {
  const ScenePreset preset = LoadPreset(argv[1]);
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  Renderer r(lib);
  const SensorPreset zed = LoadSensorPreset("zed_2k");
  const bool with_hh = argc > 2 && std::string(argv[2]) == "hh";
  for (int variant = with_hh ? 0 : 1; variant < 2; ++variant) {
    // Both variants match the same noisy pair (the sensor file's image noise and P1/P2);
    // before (the 8.6 s): MODE_HH over 256 disparities from 0.
    StereoMatchParams p = zed.stereo_matching.value_or(StereoMatchParams{});
    if (variant == 0) p.mode = StereoMatchParams::Mode::kHh, p.auto_min_disparity = false, p.min_disparity = 0, p.num_disparities = 256;
    double wall = 0, cpu = 0, match = 0; long valid = 0, surf = 0; double se = 0; long n = 0; long valid_r = 0, surf_r = 0;
    for (int s = 0; s < 2; ++s) {
      const Scene scene = GenerateScene(preset, lib, SceneSeed(77, s));
      r.SetScene(SceneAtFrame(scene, 0));
      for (int c = 0; c < 2; ++c) {
        CameraSpec cam = scene.cameras[c];
        cam.min_depth_m = variant ? zed.min_depth_m : 0.3; cam.max_depth_m = variant ? zed.max_depth_m : 20;
        const auto t0 = std::chrono::steady_clock::now(); const std::clock_t c0 = std::clock();
        const StereoMatchResult m = RenderAndMatchStereo(r, cam, 0.12, p, 1, s * 4 + c);
        wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        cpu += double(std::clock() - c0) / CLOCKS_PER_SEC; match += m.match_ms / 1000;
        for (int y = 0; y < m.depth_exact.rows; ++y) for (int x = 0; x < m.depth_exact.cols; ++x) {
          const float ze = m.depth_exact.at<float>(y, x), zm = m.depth_measured.at<float>(y, x);
          if (!(ze > 0)) continue; ++surf; if (x >= 256) { ++surf_r; if (zm > 0) ++valid_r; }
          if (zm > 0) { ++valid; const double e = zm - ze; if (std::abs(e) < 0.5) { se += e * e; ++n; } }
        }
      }
    }
    std::printf("%s: match %.2f s/frame (wall incl. render %.2f s, cpu %.2f s), fill rate %.4f (columns >= 256: %.4f), sigma_z %.4f m (|e|<0.5 m, %ld px)\n",
                variant ? "zed_2k (sensor file)" : "hh_256", match / 4, wall / 4, cpu / 4, double(valid) / surf, double(valid_r) / surf_r, std::sqrt(se / n), n);
  }
}
