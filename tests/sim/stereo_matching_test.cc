// Faithful stereo (sim/stereo_matching.h): on textured planes the depth error grows with
// z^2 (sigma_z = z^2 sigma_d / (f b)); a textureless plane gives stereo-mismatch reasons,
// not wrong depth; the active dot pattern makes it measurable; exact disparity; parsing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/random.h"
#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/renderer.h"
#include "sim/stereo_matching.h"
#include "tests/sim/test_meshes.h"

namespace testbed {
namespace {

using test_meshes::MakeModel;

// A quad whose material is white (the stereo tests put their own textures on it).
Mesh WhiteQuad(float sx, float sy) {
  Mesh m = test_meshes::Quad(sx, sy);
  m.materials[0].base_color = {1, 1, 1};
  return m;
}

std::shared_ptr<Texture> NoiseTexture(int n, std::uint64_t seed) {
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = n;
  RandomStream rng(seed);
  for (int i = 0; i < n * n; ++i) {
    const auto v = static_cast<std::uint8_t>(rng.UniformInt(30, 230));
    for (int c = 0; c < 3; ++c) tex->rgb.push_back(v);
  }
  return tex;
}

Scene PlaneScene(int obj_id, double z, double slant_rad) {
  Scene s;
  s.support.enabled = false;
  s.lights.clear();
  s.ambient = 1.0;
  s.background = {0, 0, 0};
  ObjectInstance inst;
  inst.obj_id = obj_id;
  inst.world_from_obj.linear() = Eigen::AngleAxisd(slant_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, z);
  s.instances.push_back(inst);
  return s;
}

CameraSpec StereoCam() {
  CameraSpec cam;  // 640 x 480, f 525
  cam.min_depth_m = 0.3;
  cam.max_depth_m = 10;
  return cam;
}

// Textured planes scaled with distance (the image looks alike at every z), slanted so
// that the disparity's fractional part varies across the image.
TEST(StereoMatching, DepthErrorGrowsWithZSquared) {
  const double baseline = 0.12;
  ModelLibrary lib;
  std::vector<double> zs;
  for (double z = 1.0; z <= 5.01; z += 0.5) zs.push_back(z);
  for (std::size_t i = 0; i < zs.size(); ++i) {
    Mesh q = WhiteQuad(static_cast<float>(2.0 * zs[i]), static_cast<float>(1.5 * zs[i]));
    q.materials[0].texture = NoiseTexture(384, 17);
    lib.Add(MakeModel(static_cast<int>(i) + 1, q));
  }
  Renderer r(lib);
  StereoMatchParams p;
  p.num_disparities = 80;
  p.ir_noise_sigma = 0.04;  // noise-limited matching: sigma_d in px alike at every z
  std::vector<double> lx, ly;
  for (std::size_t i = 0; i < zs.size(); ++i) {
    r.SetScene(PlaneScene(static_cast<int>(i) + 1, zs[i], 0.3));
    const StereoMatchResult m = RenderAndMatchStereo(r, StereoCam(), baseline, p, 1, 0);
    double sum2 = 0, zsum = 0;
    int n = 0, surface = 0, outliers = 0;
    for (int y = 20; y < 460; ++y) {
      for (int x = 100; x < 620; ++x) {
        const float ze = m.depth_exact.at<float>(y, x);
        if (!(ze > 0)) continue;
        ++surface;
        const float zm = m.depth_measured.at<float>(y, x);
        if (!(zm > 0)) continue;
        const double dd = m.disparity_measured.at<float>(y, x) - m.disparity_exact.at<float>(y, x);
        if (std::abs(dd) > 1.0) {
          ++outliers;
          continue;
        }
        sum2 += (zm - ze) * (zm - ze);
        zsum += ze;
        ++n;
      }
    }
    ASSERT_GT(n, surface * 8 / 10) << "z " << zs[i];
    EXPECT_LT(outliers, surface / 50) << "z " << zs[i];
    const double rms = std::sqrt(sum2 / n);
    lx.push_back(std::log(zsum / n));
    ly.push_back(std::log(rms));
    const double sigma_d = rms * 525 * baseline / std::pow(zsum / n, 2);
    EXPECT_LT(sigma_d, 0.3) << "z " << zs[i] << ": disparity error (px)";
    std::printf("z %.2f rms %.5f m sigma_d %.4f px valid %d / %d outliers %d\n", zsum / n, rms, sigma_d, n, surface, outliers);
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(lx.size());
  for (std::size_t i = 0; i < lx.size(); ++i) {
    sx += lx[i];
    sy += ly[i];
    sxx += lx[i] * lx[i];
    sxy += lx[i] * ly[i];
  }
  const double exponent = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  EXPECT_NEAR(exponent, 2.0, 0.3);
}

TEST(StereoMatching, TexturelessPlaneIsMismatchNotWrongDepth) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, WhiteQuad(6.0f, 4.5f)));
  Renderer r(lib);
  Scene s = PlaneScene(1, 2.0, 0.0);
  s.lights = {Light{}};
  s.ambient = 0.3;
  r.SetScene(s);
  StereoMatchParams p;
  p.num_disparities = 64;
  const double baseline = 0.1;
  for (bool active : {false, true}) {
    p.active = active;
    const StereoMatchResult m = RenderAndMatchStereo(r, StereoCam(), baseline, p, 1, 0);
    int surface = 0, valid = 0, bad = 0, mismatch = 0;
    for (int y = 0; y < 480; ++y) {
      for (int x = 64; x < 640; ++x) {
        const float ze = m.depth_exact.at<float>(y, x);
        ASSERT_GT(ze, 0);
        EXPECT_NEAR(m.disparity_exact.at<float>(y, x), 525 * baseline / ze, 1e-3);
        ++surface;
        const float zm = m.depth_measured.at<float>(y, x);
        if (zm > 0) {
          ++valid;
          if (std::abs(zm - ze) > 0.05 * ze) ++bad;
          EXPECT_EQ(m.invalid_reason.at<std::uint8_t>(y, x), 0);
        } else if (m.invalid_reason.at<std::uint8_t>(y, x) == 6) {
          ++mismatch;
        }
      }
    }
    EXPECT_LE(bad, valid / 50 + 1) << "active " << active;
    if (!active) {
      EXPECT_GT(mismatch, surface * 8 / 10);
    } else {
      EXPECT_GT(valid, surface * 7 / 10);
    }
  }
}

TEST(StereoMatching, DeterministicAndParsedStrictly) {
  ModelLibrary lib;
  Mesh q = WhiteQuad(3.0f, 2.0f);
  q.materials[0].texture = NoiseTexture(128, 3);
  lib.Add(MakeModel(1, q));
  Renderer r(lib);
  r.SetScene(PlaneScene(1, 1.5, 0.2));
  const StereoMatchParams p =
      ParseStereoMatchParams(R"({"active": true, "ir_noise_sigma": 0.02, "num_disparities": 64, "mode": "sgbm"})", "zed");
  EXPECT_TRUE(p.active);
  EXPECT_EQ(p.mode, StereoMatchParams::Mode::kSgbm);
  const StereoMatchResult a = RenderAndMatchStereo(r, StereoCam(), 0.1, p, 7, 2);
  const StereoMatchResult b = RenderAndMatchStereo(r, StereoCam(), 0.1, p, 7, 2);
  const StereoMatchResult c = RenderAndMatchStereo(r, StereoCam(), 0.1, p, 8, 2);
  EXPECT_EQ(cv::countNonZero(a.left != b.left), 0);
  EXPECT_EQ(cv::countNonZero(a.depth_measured != b.depth_measured), 0);
  EXPECT_GT(cv::countNonZero(a.left != c.left), 1000);
  EXPECT_GE(a.render_ms, 0);
  EXPECT_GT(a.match_ms, 0);
  const auto message = [](const char* text) {
    try {
      ParseStereoMatchParams(text, "zed");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"blocksize": 5})").find("zed: /blocksize: "), std::string::npos);
  EXPECT_NE(message(R"({"num_disparities": 20})").find("zed: /num_disparities: "), std::string::npos);
  EXPECT_NE(message(R"({"mode": "bm"})").find("zed: /mode: "), std::string::npos);
  EXPECT_NE(message(R"({"active": 1})").find("zed: /active: "), std::string::npos);
  EXPECT_NE(message(R"({"subpixel": "gauss"})").find("zed: /subpixel: "), std::string::npos);
  EXPECT_NE(message(R"({"subpixel_window": 8})").find("subpixel_window"), std::string::npos);
  EXPECT_NE(message(R"({"subpixel_min_score": 2})").find("subpixel_min_score"), std::string::npos);
  EXPECT_EQ(ParseStereoMatchParams(R"({"subpixel": "zncc_equiangular"})", "zed").subpixel,
            StereoMatchParams::Subpixel::kZnccEquiangular);
}

// The ZNCC sub-pixel stage on a synthetic pair: a random texture and its copy shifted by
// 20 + frac px (bilinear); from the rounded disparity it recovers frac for every fraction
// (no locking: mean error < 0.05 px, RMS < 0.1 px) and is bit-identical run to run.
TEST(StereoMatching, ZnccSubpixelRecoversFraction) {
  RandomStream rng(5);
  cv::Mat tex(120, 240, CV_32F);
  for (int y = 0; y < tex.rows; ++y)
    for (int x = 0; x < tex.cols; ++x) tex.at<float>(y, x) = static_cast<float>(rng.Uniform(0, 255));
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.0);
  StereoMatchParams p;
  p.subpixel = StereoMatchParams::Subpixel::kZnccParabola;
  for (double frac : {0.0, 0.25, 0.5, 0.75}) {
    const double d_true = 20 + frac;
    cv::Mat mx(tex.size(), CV_32F), my(tex.size(), CV_32F);
    for (int y = 0; y < tex.rows; ++y)
      for (int x = 0; x < tex.cols; ++x) {
        mx.at<float>(y, x) = static_cast<float>(x + d_true);  // right(x) = left(x + d)
        my.at<float>(y, x) = static_cast<float>(y);
      }
    cv::Mat left, right;
    tex.convertTo(left, CV_8U);
    cv::Mat rf;
    cv::remap(tex, rf, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    rf.convertTo(right, CV_8U);
    const cv::Mat d16(tex.size(), CV_16S, cv::Scalar(static_cast<int>(std::lround(d_true)) * 16));
    cv::Mat disp, again;
    const int n = RefineSubpixelZncc(left, right, d16, p, &disp);
    RefineSubpixelZncc(left, right, d16, p, &again);
    EXPECT_EQ(cv::countNonZero(disp != again), 0);
    double sum = 0, sum2 = 0;
    int m = 0;
    for (int y = 10; y < 110; ++y)
      for (int x = 40; x < 200; ++x) {
        const double e = disp.at<float>(y, x) - d_true;
        sum += e;
        sum2 += e * e;
        ++m;
      }
    std::printf("zncc frac %.2f: refined %d, mean error %.4f px, rms %.4f px\n", frac, n, sum / m, std::sqrt(sum2 / m));
    EXPECT_GT(n, m);
    EXPECT_LT(std::fabs(sum / m), 0.05) << frac;
    EXPECT_LT(std::sqrt(sum2 / m), 0.1) << frac;
  }
}

}  // namespace
}  // namespace testbed
