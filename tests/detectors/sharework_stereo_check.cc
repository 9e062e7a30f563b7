// Not built by CMake (no *_test.cc): the zed_2k before/after measurement of the README
// (detectors/workspace/README.md, "zed_2k stereo"). Build from the build folder:
//   g++ -O2 -std=c++17 -I.. -I/usr/include/eigen3 -I/usr/include/opencv4 -I/usr/include/bullet \
//     ../tests/detectors/sharework_stereo_check.cc -o stereo_check sim/libtestbed_sim.a scenes/libtestbed_scenes.a \
//     models/libtestbed_models.a core/libtestbed_core.a -lopencv_core -lopencv_imgproc -lopencv_calib3d \
//     -lopencv_imgcodecs -lembree3 -ltbb -lassimp -lcrypto -lpthread -ltinygltf -lBulletDynamics -lBulletCollision -lLinearMath -lpng -ljpeg -lz
//   ./stereo_check ../assets/scenes/shopfloor_items.json [--seed 77] [--scenes 2] [--cams 2]
//                  [--crop W H] [--cpu] VARIANT...
// --cpu: also the process CPU seconds of StereoSGBM::compute alone per frame (a second
// match of the same pair; wall times suffer from other sessions' load, CPU time does not).
// Variants (each matches the same noisy pairs: the sensor file's image noise, P1/P2,
// block size, uniqueness, speckle settings unless the variant changes them):
//   zed        the sensor file's matcher (MODE_SGBM_3WAY, disparities from its 1.8-20 m range,
//              speckle filter 100 px / 2 px); zed_s0: the same without the speckle filter
//   hh256      the old reference: MODE_HH over 256 disparities from 0, range gate 0.3-20 m,
//              no speckle filter
//   hh_b       MODE_HH over the sensor's bounded range, no speckle filter
//   3way256    MODE_SGBM_3WAY over 0..256, gate 0.3-20 m, no speckle filter
//   sgbm_b     MODE_SGBM (5 paths) over the bounded range, no speckle filter
//   hh256_g    hh256 with the sensor's 1.8-20 m range gate (the gate alone)
//   X_uN       any of the above with uniqueness_ratio N (e.g. zed_u30, hh256_u0)
//   X_sW       ... with a speckle filter, window W, range 2 (e.g. zed_s100); combine: zed_u25_s100
// Per variant: matching time per frame, fill rate (valid / surfaces inside the gate),
// sigma_z over |e| < 0.5 m (the README's figure), the share of valid pixels with
// |e| >= 0.5 m (gross errors), and on the pixels BOTH this variant and the first
// variant given fill ("common"): sigma_z of each. The first variant is the reference.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cctype>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "sim/renderer.h"
#include "sim/sensor.h"
#include "sim/stereo_matching.h"
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <time.h>
using namespace testbed;

namespace {
struct Variant {
  std::string name;
  StereoMatchParams p;
  double zmin = 1.8, zmax = 20;
};

Variant MakeVariant(const std::string& name, const SensorPreset& zed) {
  Variant v;
  v.name = name;
  v.p = zed.stereo_matching.value_or(StereoMatchParams{});
  v.zmin = zed.min_depth_m;
  v.zmax = zed.max_depth_m;
  std::string base = name;
  std::vector<std::string> mods;
  for (std::size_t k; (k = base.rfind('_')) != std::string::npos && k + 1 < base.size() &&
                      (base[k + 1] == 'u' || base[k + 1] == 's') && std::isdigit(static_cast<unsigned char>(base.back()));) {
    mods.push_back(base.substr(k + 1));
    base = base.substr(0, k);
  }
  if (base == "zed") {
  } else if (base == "hh256" || base == "hh256_g" || base == "3way256") {
    v.p.mode = base == "3way256" ? StereoMatchParams::Mode::kSgbm3Way : StereoMatchParams::Mode::kHh;
    v.p.auto_min_disparity = false, v.p.min_disparity = 0, v.p.num_disparities = 256;
    v.p.speckle_window_size = 0;  // the old reference had no speckle filter (add _sN for one)
    if (base != "hh256_g") v.zmin = 0.3;
  } else if (base == "hh_b") {
    v.p.mode = StereoMatchParams::Mode::kHh, v.p.speckle_window_size = 0;
  } else if (base == "sgbm_b") {
    v.p.mode = StereoMatchParams::Mode::kSgbm, v.p.speckle_window_size = 0;
  } else {
    std::fprintf(stderr, "unknown variant %s\n", name.c_str());
    std::exit(2);
  }
  for (const std::string& m : mods) {
    const int n = std::atoi(m.c_str() + 1);
    if (m[0] == 'u') v.p.uniqueness_ratio = n;
    if (m[0] == 's') v.p.speckle_window_size = n, v.p.speckle_range = 2;
  }
  return v;
}

// Process CPU seconds of StereoSGBM::compute alone on the matched pair, with the search
// range and padding of sim/stereo_matching.cc's MatchPair (timing only: the figures come
// from RenderAndMatchStereo). CPU time is not inflated by the other sessions' load.
double MatchCpuSeconds(const StereoMatchResult& m, const CameraSpec& cam, const StereoMatchParams& p) {
  const double fb = cam.intrinsics.fx * 0.12;
  const int W = cam.intrinsics.width;
  int min_disp = p.min_disparity;
  if (p.auto_min_disparity) min_disp = std::max(0, static_cast<int>(std::floor(fb / cam.max_depth_m)) - 1);
  int num = p.num_disparities;
  if (num == 0) {
    num = static_cast<int>(std::ceil((fb / std::max(cam.min_depth_m, 1e-3) + 1 - min_disp) / 16.0)) * 16;
    num = std::max(16, std::min(num, (W / 2) / 16 * 16));
  }
  const int bs2 = p.block_size * p.block_size;
  const bool rec = p.p1 == 0 && p.p2 == 0;
  const int mode = p.mode == StereoMatchParams::Mode::kHh ? cv::StereoSGBM::MODE_HH
                 : p.mode == StereoMatchParams::Mode::kSgbm ? cv::StereoSGBM::MODE_SGBM
                 : p.mode == StereoMatchParams::Mode::kSgbm3Way ? cv::StereoSGBM::MODE_SGBM_3WAY : cv::StereoSGBM::MODE_HH4;
  auto sgbm = cv::StereoSGBM::create(min_disp, num, p.block_size, rec ? 8 * bs2 : p.p1, rec ? 32 * bs2 : p.p2,
                                     p.disp12_max_diff, p.pre_filter_cap, p.uniqueness_ratio, p.speckle_window_size,
                                     p.speckle_range, mode);
  cv::Mat lp, rp, d;
  timespec t0, t1;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
  cv::copyMakeBorder(m.left, lp, 0, 0, min_disp + num, 0, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::copyMakeBorder(m.right, rp, 0, 0, min_disp + num, 0, cv::BORDER_CONSTANT, cv::Scalar(0));
  sgbm->compute(lp, rp, d);
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
  return (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
}

struct Acc {
  double match_s = 0, cpu_s = 0;
  long surf = 0, valid = 0, gross = 0, n = 0, common = 0, n_common = 0;
  double se = 0, se_common = 0, se_common_ref = 0, bias = 0;
  long hist[6] = {0, 0, 0, 0, 0, 0};  // |disparity error| < 0.25, 0.5, 1, 2, 5, >= 5 px
};
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: stereo_check PRESET.json [--seed S] [--scenes N] [--cams N] [--crop W H] VARIANT...\n");
    return 2;
  }
  const ScenePreset preset = LoadPreset(argv[1]);
  std::uint64_t seed = 77;
  int scenes = 2, cams = 2, crop_w = 0, crop_h = 0;
  bool timing = false;
  std::vector<std::string> names;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seed") seed = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--scenes") scenes = std::atoi(argv[++i]);
    else if (a == "--cpu") timing = true;
    else if (a == "--cams") cams = std::atoi(argv[++i]);
    else if (a == "--crop") crop_w = std::atoi(argv[++i]), crop_h = std::atoi(argv[++i]);
    else if (a == "hh") names.push_back("hh256"), names.push_back("zed");  // the old call
    else names.push_back(a);
  }
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  Renderer r(lib);
  const SensorPreset zed = LoadSensorPreset("zed_2k");
  std::vector<Variant> vs;
  for (const auto& n : names) vs.push_back(MakeVariant(n, zed));
  std::vector<Acc> acc(vs.size());
  for (int s = 0; s < scenes; ++s) {
    const Scene scene = GenerateScene(preset, lib, SceneSeed(seed, s));
    r.SetScene(SceneAtFrame(scene, 0));
    for (int c = 0; c < cams && c < static_cast<int>(scene.cameras.size()); ++c) {
      CameraSpec cam = scene.cameras[c];
      if (crop_w > 0) {  // a centred window of the same camera (same fx, shifted principal point)
        cam.intrinsics.cx -= (cam.intrinsics.width - crop_w) / 2;
        cam.intrinsics.cy -= (cam.intrinsics.height - crop_h) / 2;
        cam.intrinsics.width = crop_w, cam.intrinsics.height = crop_h;
      }
      cv::Mat ref_valid, ref_err;
      for (std::size_t k = 0; k < vs.size(); ++k) {
        cam.min_depth_m = vs[k].zmin, cam.max_depth_m = vs[k].zmax;
        const StereoMatchResult m = RenderAndMatchStereo(r, cam, 0.12, vs[k].p, 1, s * 4 + c);
        Acc& a = acc[k];
        a.match_s += m.match_ms / 1000;
        if (timing) a.cpu_s += MatchCpuSeconds(m, cam, vs[k].p);
        cv::Mat valid(m.depth_exact.size(), CV_8U, cv::Scalar(0)), err(m.depth_exact.size(), CV_32F, cv::Scalar(0));
        for (int y = 0; y < m.depth_exact.rows; ++y) for (int x = 0; x < m.depth_exact.cols; ++x) {
          const float ze = m.depth_exact.at<float>(y, x), zm = m.depth_measured.at<float>(y, x);
          // Surfaces inside the sensor's own 1.8-20 m gate (the same pixels for every variant).
          if (!(ze >= zed.min_depth_m && ze <= zed.max_depth_m)) continue;
          ++a.surf;
          if (!(zm > 0)) continue;
          ++a.valid;
          const double e = zm - ze;
          valid.at<std::uint8_t>(y, x) = 1, err.at<float>(y, x) = static_cast<float>(e);
          if (std::abs(e) < 0.5) a.se += e * e, a.bias += e, ++a.n; else ++a.gross;
          const double ed = std::abs(m.disparity_measured.at<float>(y, x) - m.disparity_exact.at<float>(y, x));
          ++a.hist[ed < 0.25 ? 0 : ed < 0.5 ? 1 : ed < 1 ? 2 : ed < 2 ? 3 : ed < 5 ? 4 : 5];
        }
        if (k == 0) { ref_valid = valid, ref_err = err; continue; }
        for (int y = 0; y < valid.rows; ++y) for (int x = 0; x < valid.cols; ++x) {
          if (!valid.at<std::uint8_t>(y, x) || !ref_valid.at<std::uint8_t>(y, x)) continue;
          ++a.common;
          const double e = err.at<float>(y, x), er = ref_err.at<float>(y, x);
          if (std::abs(e) < 0.5 && std::abs(er) < 0.5) a.se_common += e * e, a.se_common_ref += er * er, ++a.n_common;
        }
      }
    }
  }
  const int frames = scenes * cams;
  std::printf("%d frames (%d scenes x %d cameras of %s, seed %llu)%s, reference = %s\n", frames, scenes, cams, argv[1],
              static_cast<unsigned long long>(seed), crop_w ? (" crop " + std::to_string(crop_w) + "x" + std::to_string(crop_h)).c_str() : "",
              vs[0].name.c_str());
  std::printf("%-16s %9s %9s %7s %9s %8s | %8s %11s %11s\n", "variant", "match s", "cpu s", "fill", "sigma_z m", "gross",
              "common", "sigma_z com", "ref sig com");
  for (std::size_t k = 0; k < vs.size(); ++k) {
    const Acc& a = acc[k];
    std::printf("%-16s %9.2f %9.2f %7.4f %9.4f %8.4f", vs[k].name.c_str(), a.match_s / frames, a.cpu_s / frames, double(a.valid) / a.surf,
                std::sqrt(a.se / a.n), double(a.gross) / a.valid);
    if (k > 0) std::printf(" | %8.4f %11.4f %11.4f", double(a.common) / a.surf, std::sqrt(a.se_common / a.n_common),
                           std::sqrt(a.se_common_ref / a.n_common));
    std::printf("\n");
  }
  std::printf("%-16s %8s  share of valid pixels by |disparity error| (px): <0.25 <0.5 <1 <2 <5 >=5; fill within 1 px\n", "variant", "bias m");
  for (std::size_t k = 0; k < vs.size(); ++k) {
    const Acc& a = acc[k];
    std::printf("%-16s %8.4f ", vs[k].name.c_str(), a.bias / a.n);
    for (long h : a.hist) std::printf(" %.3f", double(h) / a.valid);
    std::printf("  %.4f\n", double(a.hist[0] + a.hist[1] + a.hist[2]) / a.surf);
  }
}
