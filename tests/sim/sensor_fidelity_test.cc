// Sensors against their published figures (issue 18), measured the way the issue measured
// them: large matte planes (fronto-parallel and tilted), residual std of a plane fit in a
// central window, dark rooms, the BOP px_count_valid of the written depth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "core/random.h"
#include "models/procedural.h"
#include "sim/sensor.h"
#include "tests/sim/sensor_test_util.h"
#include "tests/sim/test_meshes.h"

namespace testbed {
namespace {

using sensor_test::BoxLibrary;
using sensor_test::BoxScene;
using sensor_test::PlaneScene;

// fidelity::FitInversePlane's residual std (m) over the window [x0, x1) x [y0, y1) (-1 with
// fewer than 50 valid pixels). `expected_rms` (optional): the RMS of Nguyen's total sigma
// over the same pixels (exact z and angle).
double InversePlaneStd(const SensorFrame& f, const StructuredLightParams* sl, int x0, int y0,
                       int x1, int y1, int* n_out, double* expected_rms = nullptr) {
  const fidelity::PlaneFit fit = fidelity::FitInversePlane(f.frame.image.depth, cv::Rect(x0, y0, x1 - x0, y1 - y0), 50);
  *n_out = fit.valid;
  if (sl && expected_rms && fit.valid > 0) {
    double exp2 = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        if (!(f.frame.image.depth.at<float>(y, x) > 0)) continue;
        const cv::Vec3f n = f.frame.gt.normals.at<cv::Vec3f>(y, x);
        const Eigen::Vector3d d = Eigen::Vector3d((x - 319.5) / 580.0, (y - 239.5) / 580.0, 1).normalized();
        const double th = std::acos(std::min(1.0, std::fabs(n[0] * d.x() + n[1] * d.y() + n[2] * d.z())));
        const double s = AxialSigmaNguyen(*sl, f.depth_exact.at<float>(y, x), th);
        exp2 += s * s;
      }
    *expected_rms = std::sqrt(exp2 / fit.valid);
  }
  return fit.sigma_m;
}

int CountReason(const cv::Mat& reason, DepthInvalid r, cv::Rect roi) {
  return cv::countNonZero(reason(roi) == static_cast<int>(r));
}

// Item 3: Nguyen's sigma_z is the total (quantisation included): the delivered depth's
// std matches his curve within 10 % from 1 to 3.5 m.
TEST(SensorFidelity, KinectTotalNoiseMatchesNguyen) {
  ModelLibrary lib;
  Renderer r(lib);
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  SensorSimulator sim(r, p);
  for (double z : {1.0, 2.0, 3.5}) {
    const Scene s = PlaneScene(z);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], RenderOptions{}, 1001, 0);
    int n = 0;
    const double sd = InversePlaneStd(f, nullptr, 120, 90, 520, 390, &n);
    const double nguyen = AxialSigmaNguyen(p.structured_light, z, 0.0);
    std::printf("kinect_v1 z=%.1f m: sigma %.2f mm, Nguyen %.2f mm, ratio %.3f (n %d)\n", z,
                sd * 1e3, nguyen * 1e3, sd / nguyen, n);
    EXPECT_GT(n, 100000) << z;
    EXPECT_NEAR(sd / nguyen, 1.0, 0.10) << "z " << z;
  }
}

// Item 2: axial noise versus the plane's tilt at 1.5 m (Nguyen 2012: flat to 60 deg,
// growing past 70 deg; 5.5 mm at 75 deg, 8.7 mm at 80 deg), and the window filter keeps
// the steep plane.
TEST(SensorFidelity, KinectTiltFollowsNguyen) {
  ModelLibrary lib;
  Renderer r(lib);
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  SensorSimulator sim(r, p);
  RenderOptions ro;
  ro.normals = true;
  ro.color = false;
  double sigma0 = 0;
  for (double tilt : {0.0, 30.0, 45.0, 60.0, 75.0, 80.0}) {
    const Scene s = fidelity::TiltedPlaneScene(1.5, tilt);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], ro, 1002, 0);
    // A band of rows around the centre (the depth changes fast along rows when tilted).
    const cv::Rect win(160, 225, 320, 30);
    int n = 0;
    double expected = 0;
    const double sd =
        InversePlaneStd(f, &p.structured_light, win.x, win.y, win.x + win.width, win.y + win.height, &n, &expected);
    const int edge = CountReason(f.invalid_reason, DepthInvalid::kEdgeFilter, win);
    const double area = win.area();
    if (tilt == 0.0) sigma0 = sd;
    std::printf("tilt %2.0f deg: sigma %.2f mm, Nguyen %.2f mm, ratio %.3f, x tilt0 %.3f, valid %.1f %%, "
                "edge filter %.1f %%\n",
                tilt, sd * 1e3, expected * 1e3, sd / expected, sd / sigma0, 100.0 * n / area,
                100.0 * edge / area);
    EXPECT_NEAR(sd / expected, 1.0, 0.15) << "tilt " << tilt;
    if (tilt <= 60) {
      EXPECT_LT(sd / sigma0, 1.15) << "tilt " << tilt;
    }
    EXPECT_LT(edge, 0.05 * area) << "tilt " << tilt;
    // Grazing dropout (70 -> 85 deg) thins the plane; the rest survives.
    EXPECT_GT(n, (tilt < 70 ? 0.95 : 0.2) * area) << "tilt " << tilt;
  }
}

// Item 4: the box's non-shadow (right) edge, box top 1.0 m over a wall at 1.3 m, as Nguyen
// 2012 measured lateral noise (a plank before a plane, the edge column per row): over 100
// rows x 4 draws the edge column's std is Nguyen's 0.8 px within 15 %, its mean sits at the
// true edge (within half a pixel; it was 2.3 px inside), and the shadow on the other side
// keeps its geometric width f b (1 / z1 - 1 / z2) within 5 %.
TEST(SensorFidelity, KinectEdgeJitterMatchesNguyenLateral) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  const Scene s = BoxScene(1.3, 0.3f);
  r.SetScene(s);
  const SensorPreset p = LoadSensorPreset("kinect_v1");
  RenderOptions ro;
  ro.color = false;
  std::vector<double> off, shadow;
  for (int k = 0; k < 4; ++k) {
    const SensorFrame f = SensorSimulator(r, p).Capture(s.cameras[0], ro, 1001 + k, 0);
    const fidelity::BoxEdge e = fidelity::MeasureBoxEdge(f, 190, 290);
    ASSERT_EQ(e.rows_without_true_edge, 0);
    off.insert(off.end(), e.offset_px.begin(), e.offset_px.end());
    shadow.insert(shadow.end(), e.shadow_px.begin(), e.shadow_px.end());
  }
  ASSERT_GT(off.size(), 390u);
  double m = 0, v = 0, sh_mean = 0;
  for (double o : off) m += o;
  m /= off.size();
  for (double o : off) v += (o - m) * (o - m);
  const double jitter = std::sqrt(v / (off.size() - 1));
  for (double w : shadow) sh_mean += w;
  sh_mean /= shadow.size();
  const double geo = 580.0 * 0.075 * (1 / 1.0 - 1 / 1.3);
  std::printf("kinect_v1 edge: jitter %.3f px (Nguyen 0.8), offset %+.3f px, shadow %.2f px (geometry %.2f)\n",
              jitter, m, sh_mean, geo);
  EXPECT_NEAR(jitter / 0.8, 1.0, 0.15);
  EXPECT_LT(std::fabs(m), 0.5);
  EXPECT_NEAR(sh_mean / geo, 1.0, 0.05);
}

// Item 6 (multipath half): azure_kinect_nfov with multipath on, a concave corner of two
// 2 x 2 m walls (IR reflectance 0.8^2.2) seen from 1.7 m along its bisector. On the corner
// line the indirect / direct amplitude matches the one-bounce integral (about rho / 2, the
// form factor of a perpendicular half-plane) within 15 %; the range error (multipath on
// minus off, tap noise off) is positive next to the line and larger 75 px away (longer
// paths); with the preset's ambiguity threshold the line's pixels are flagged
// `multipath`, all flagged pixels within 30 px of the line (where the other wall is
// close). At half the preset's resolution (320 x 288) to keep the test short.
TEST(SensorFidelity, AzureMultipathConcaveCorner) {
  ModelLibrary lib = sensor_test::CornerLibrary();
  Renderer r(lib);
  const CameraSpec cam = sensor_test::CornerCamera();
  r.SetScene(sensor_test::CornerScene());
  SensorPreset p = LoadSensorPreset("azure_kinect_nfov");
  p.effects.tof_noise = false;
  p.tof.edge_filter = false;
  p.tof.multipath_grid = 2;  // the far field matters little on the line; 4 shadow passes
  p = sensor_test::HalfRes(p);  // the physics does not depend on it; the near field is 4x cheaper
  RenderOptions ro;
  ro.color = false;
  const SensorFrame off = SensorSimulator(r, p).Capture(cam, ro, 1001, 0);
  p.tof.multipath = true;
  const SensorFrame on = SensorSimulator(r, p).Capture(cam, ro, 1001, 0);
  ASSERT_FALSE(on.multipath_ratio.empty());
  const CameraSpec ec = ApplyPresetToCamera(cam, p);
  const CameraIntrinsics& in = ec.intrinsics;
  const int W = in.width, H = in.height;
  double ratio_sim = 0, ratio_int = 0, bias_line = 0, bias_away = 0;
  int n = 0, n_flag = 0, flag_far = 0;
  for (int y = H / 2 - 50; y < H / 2 + 50; y += 12) {
    int xc = 0;
    for (int x = 1; x < W; ++x)
      if (off.depth_exact.at<float>(y, x) > off.depth_exact.at<float>(y, xc)) xc = x;
    const double z = off.depth_exact.at<float>(y, xc);
    const Eigen::Vector3d xw = ec.world_from_cam * Eigen::Vector3d(z * (xc - in.cx) / in.fx, z * (y - in.cy) / in.fy, z);
    ratio_sim += on.multipath_ratio.at<float>(y, xc);
    ratio_int += sensor_test::CornerIndirectRatio(xw, ec.world_from_cam.translation(), std::pow(0.8, 2.2));
    // The line's own pixels are flagged: the first pixel beside it with depth in both.
    int xl = xc;
    while (xl > xc - 30 && !(on.frame.image.depth.at<float>(y, xl) > 0 && off.frame.image.depth.at<float>(y, xl) > 0)) --xl;
    bias_line += on.frame.image.depth.at<float>(y, xl) - off.frame.image.depth.at<float>(y, xl);
    bias_away += on.frame.image.depth.at<float>(y, xc - 75) - off.frame.image.depth.at<float>(y, xc - 75);
    for (int x = 0; x < W; ++x) {
      if (on.invalid_reason.at<std::uint8_t>(y, x) != static_cast<int>(DepthInvalid::kMultipath)) continue;
      ++n_flag;
      flag_far += std::abs(x - xc) > 30;
    }
    ++n;
  }
  std::printf("corner line: indirect/direct %.3f (integral %.3f), bias %.2f mm beside the line, %.2f mm 75 px away; "
              "%d flagged on the sampled rows (%d beyond 30 px)\n",
              ratio_sim / n, ratio_int / n, bias_line / n * 1e3, bias_away / n * 1e3, n_flag, flag_far);
  EXPECT_NEAR(ratio_sim / ratio_int, 1.0, 0.15);
  EXPECT_GT(bias_line / n, 2e-4);
  EXPECT_GT(bias_away, 2 * bias_line);  // the path difference grows away from the line
  EXPECT_GT(n_flag, n);
  EXPECT_EQ(flag_far, 0);
}

// Item 1: an active sensor lights the scene itself: a dark room (ambient 0.2, no lights)
// gives the same depth as a bright one; ambient IR (sunlight) washes the pattern out.
TEST(SensorFidelity, ActiveSensorsIndependentOfRoomLight) {
  ModelLibrary lib;
  Renderer r(lib);
  Scene bright = PlaneScene(2.0);
  Scene dark = bright;
  dark.ambient = 0.2;
  RenderOptions ro;
  ro.color = false;
  const cv::Rect win(120, 90, 400, 300);
  for (const char* name : {"kinect_v1", "azure_kinect_nfov"}) {
    SensorPreset preset = LoadSensorPreset(name);
    // One ToF sub-ray per pixel (9x less rendering): on a plane the sub-rays agree and the
    // taps' noise is the same (the amplitude is their sum).
    preset.effects.flying_pixels = false;
    SensorSimulator sim(r, preset);
    r.SetScene(bright);
    const SensorFrame a = sim.Capture(bright.cameras[0], ro, 1003, 0);
    r.SetScene(dark);
    const SensorFrame b = sim.Capture(dark.cameras[0], ro, 1003, 0);
    const int dark_px = CountReason(b.invalid_reason, DepthInvalid::kDarkOrSpecular, win);
    int n = 0;
    const double sd = sensor_test::PlaneResidualStd(b.frame.image.depth, win.x, win.y,
                                                    win.x + win.width, win.y + win.height, &n);
    std::printf("%s dark room: dark_or_specular %d px, valid %d, sigma %.2f mm\n", name, dark_px,
                n, sd * 1e3);
    EXPECT_EQ(cv::norm(a.frame.image.depth, b.frame.image.depth, cv::NORM_INF), 0.0) << name;
    EXPECT_LT(dark_px, 0.01 * win.area()) << name;
    EXPECT_GT(n, 0.9 * win.area()) << name;
    EXPECT_LT(sd, 0.017) << name;  // Microsoft's random-error specification (ToF)
    if (std::string(name) == "azure_kinect_nfov") {
      // Item 6: at the image centre within Toelgyessy et al. 2021's 3 mm upper value at
      // 2 m (+15 %), and not far below it.
      int nc = 0;
      const double sc = InversePlaneStd(b, nullptr, 288, 256, 352, 320, &nc);
      std::printf("azure_kinect_nfov z=2 m: sigma %.2f mm at the centre (n %d)\n", sc * 1e3, nc);
      EXPECT_EQ(nc, 64 * 64);
      EXPECT_LT(sc, 1.15 * 0.003);
      EXPECT_GT(sc, 0.5 * 0.003);
    }
  }
  // Sunlight: ambient IR 10 x the projector's irradiance at 0.8 m (0.16 of it reaches 2 m).
  SensorPreset sun = LoadSensorPreset("kinect_v1");
  sun.structured_light.ambient_ir = 10;
  r.SetScene(dark);
  const SensorFrame s = SensorSimulator(r, sun).Capture(dark.cameras[0], ro, 1003, 0);
  EXPECT_GT(CountReason(s.invalid_reason, DepthInvalid::kDarkOrSpecular, win), 0.99 * win.area());
}

// Item 1: the IR reflectance is a material property, not the visible colour: a box whose
// material reflects no IR is dark to the sensor however bright it looks.
TEST(SensorFidelity, IrReflectancePerMaterial) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Model m = *lib.Get(1);
  for (Material& mat : m.mesh.materials) mat.ir_reflectance = 0.0f;
  ModelLibrary black;
  black.Add(std::move(m));
  Renderer r(black);
  const Scene s = BoxScene(1.3, 0.3f);
  r.SetScene(s);
  RenderOptions ro;
  ro.color = true;
  const SensorFrame f = SensorSimulator(r, LoadSensorPreset("kinect_v1")).Capture(s.cameras[0], ro, 1004, 0);
  // The box top is the image centre: bright in colour, dark in IR.
  const cv::Rect top(280, 200, 80, 80);
  EXPECT_GT(cv::mean(f.frame.image.color(top))[1], 100.0);
  EXPECT_GT(CountReason(f.invalid_reason, DepthInvalid::kDarkOrSpecular, top), 0.95 * top.area());
}

// Item 8: BOP's px_count_valid counts the mask's pixels with valid depth in the written
// (sensor) depth; visibility stays the exact first hit.
TEST(SensorFidelity, PxCountValidOnSensorDepth) {
  ModelLibrary lib = BoxLibrary(0.3f);
  Renderer r(lib);
  const Scene s = BoxScene(1.3, 0.3f);
  r.SetScene(s);
  RenderOptions ro;
  ro.color = false;
  const SensorFrame f = SensorSimulator(r, LoadSensorPreset("kinect_v1")).Capture(s.cameras[0], ro, 1005, 0);
  // The renderer's own counts for the same (kinect_v1) camera: the exact depth.
  const Frame exact = r.Render(SensorSimulator(r, LoadSensorPreset("kinect_v1")).EffectiveCamera(s.cameras[0]), ro);
  ASSERT_EQ(f.frame.gt.instances.size(), 1u);
  const InstanceGt& g = f.frame.gt.instances[0];
  const int want = cv::countNonZero(g.mask & (f.frame.image.depth > 0));
  std::printf("px_count_valid: sensor %d, exact %d, visib %d\n", g.px_count_valid,
              exact.gt.instances[0].px_count_valid, g.px_count_visib);
  EXPECT_EQ(g.px_count_valid, want);
  EXPECT_LT(g.px_count_valid, exact.gt.instances[0].px_count_valid);  // edges drop out
  EXPECT_GT(g.px_count_valid, exact.gt.instances[0].px_count_valid * 9 / 10);
  EXPECT_EQ(g.px_count_visib, exact.gt.instances[0].px_count_visib);
}

// zed_2k faithful stereo at a quarter of its resolution (552 x 310, fx 302 px): a
// textured plane (scaled with distance, so the image looks alike at every z) slanted so
// the disparity's fractional part varies. Item 5: no pixel locking (the fraction of
// disparities within 1/16 px of an integer is near 1/8, not 94-100 %), no bias, an
// error that follows the z^2 law (sigma_d alike at every z), and the left columns matched
// wherever the true match lies inside the right image.
Mesh TexturedQuad(float sx, float sy, std::uint64_t seed) {
  Mesh m = test_meshes::Quad(sx, sy);
  m.materials[0].base_color = {1, 1, 1};
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 256;
  RandomStream rng(seed);
  for (int i = 0; i < 256 * 256; ++i) {
    const auto v = static_cast<std::uint8_t>(rng.UniformInt(30, 230));
    for (int c = 0; c < 3; ++c) tex->rgb.push_back(v);
  }
  m.materials[0].texture = tex;
  return m;
}

TEST(SensorFidelity, ZedStereoSubPixelAndRange) {
  const std::vector<double> zs = {1.0, 2.0, 4.0};
  ModelLibrary lib;
  for (std::size_t i = 0; i < zs.size(); ++i) {
    lib.Add(BuiltinModel(static_cast<int>(i) + 1, "quad_" + std::to_string(i), "test",
                         TexturedQuad(static_cast<float>(4.0 * zs[i]), static_cast<float>(2.5 * zs[i]), 29)));
  }
  Renderer r(lib);
  SensorPreset p = LoadSensorPreset("zed_2k");
  ASSERT_TRUE(p.faithful);
  CameraIntrinsics& in = *p.intrinsics;
  in.width = 552;
  in.height = 310;
  in.fx = in.fy = 302.0;
  in.cx = 275.5;
  in.cy = 154.5;
  p.min_depth_m = 0.5;  // the quarter-size camera's search range: f b / 0.5 = 72 px
  SensorSimulator sim(r, p);
  const double fb = 302.0 * p.stereo.baseline_m;
  RenderOptions ro;
  ro.color = false;
  std::vector<double> sigma_d;
  for (std::size_t i = 0; i < zs.size(); ++i) {
    Scene s;
    s.support.enabled = false;
    s.lights.clear();
    s.ambient = 1.0;
    ObjectInstance inst;
    inst.obj_id = static_cast<int>(i) + 1;
    inst.world_from_obj.linear() = Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()).toRotationMatrix();
    inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, zs[i]);
    s.instances = {inst};
    CameraSpec cam;
    cam.max_depth_m = 50;
    s.cameras = {cam};
    r.SetScene(s);
    const SensorFrame f = sim.Capture(cam, ro, 1006, 0);
    int n = 0, locked = 0, surface = 0, left_ok = 0, left_n = 0;
    double sum = 0, sum2 = 0;
    for (int y = 10; y < 300; ++y)
      for (int x = 0; x < 552; ++x) {
        const float de = f.disparity_exact.at<float>(y, x);
        if (!(de > 0)) continue;
        const float dm = f.disparity_measured.at<float>(y, x);
        if (x < 80 && x > de + 8) {  // left band whose match is inside the right image
          ++left_n;
          left_ok += dm > 0;
        }
        if (x < 100 || x > 540) continue;
        ++surface;
        if (!(dm > 0) || std::fabs(dm - de) > 1.0) continue;
        ++n;
        const double e = dm - de;
        sum += e;
        sum2 += e * e;
        locked += std::fabs(dm - std::round(dm)) < 1.0 / 16 + 1e-4;
      }
    const double bias = sum / n, rms = std::sqrt(sum2 / n);
    sigma_d.push_back(rms);
    std::printf("zed_2k/4 z=%.1f m: valid %.1f %%, pixel-locked %.1f %%, bias %.3f px, rms %.3f px "
                "(%.2f x the cheap model's %.2f px), left band valid %.1f %% of %d\n",
                zs[i], 100.0 * n / surface, 100.0 * locked / n, bias, rms,
                rms / p.stereo.sigma_disparity_px, p.stereo.sigma_disparity_px,
                left_n ? 100.0 * left_ok / left_n : 0.0, left_n);
    EXPECT_GT(n, 0.8 * surface) << zs[i];
    // Uniform: 0.125; OpenCV's parabolic refinement keeps some locking (about 0.4 here).
    EXPECT_LT(static_cast<double>(locked) / n, 0.5) << zs[i];
    EXPECT_LT(std::fabs(bias), 0.1) << zs[i];
    if (left_n > 200) {
      EXPECT_GT(left_ok, 0.7 * left_n) << zs[i];
    }
    (void)fb;
  }
  // The z^2 law: the disparity error (px) is alike at every z.
  for (double s : sigma_d) EXPECT_NEAR(s / sigma_d[0], 1.0, 0.5);
}

// Item 7: structured_light_hq's projector covers the scanner's working volume: a bare
// plane at 0.5 - 2 m loses (almost) nothing to projector shadow at the image border.
TEST(SensorFidelity, ScannerProjectorCoversWorkingVolume) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorSimulator sim(r, LoadSensorPreset("structured_light_hq"));
  RenderOptions ro;
  ro.color = false;
  for (double z : {0.5, 0.8, 2.0}) {
    const Scene s = PlaneScene(z);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], ro, 1007, 0);
    const cv::Rect all(0, 0, f.invalid_reason.cols, f.invalid_reason.rows);
    const int shadow = CountReason(f.invalid_reason, DepthInvalid::kProjectorShadow, all);
    std::printf("structured_light_hq plane z=%.1f m: projector shadow %.2f %%\n", z,
                100.0 * shadow / all.area());
    EXPECT_LT(shadow, 0.005 * all.area()) << z;
  }
}

// intel_d415 (faithful active stereo) at half its resolution (640 x 360, f 460 px): the
// dot pattern makes a textureless plane measurable; the error follows Intel's RMS formula
// z^2 subpixel / (f b) with a subpixel between Intel's best case 0.032 and 0.2 px.
TEST(SensorFidelity, IntelD415ActiveStereo) {
  ModelLibrary lib;
  Renderer r(lib);
  SensorPreset p = LoadSensorPreset("intel_d415");
  ASSERT_TRUE(p.faithful && p.stereo_matching && p.stereo_matching->active);
  CameraIntrinsics& in = *p.intrinsics;
  in.width = 640;
  in.height = 360;
  in.fx = in.fy = 460.0;
  in.cx = 319.5;
  in.cy = 179.5;
  SensorSimulator sim(r, p);
  RenderOptions ro;
  ro.color = false;
  const double fb = 460.0 * 0.0545;
  for (double z : {0.7, 1.5}) {
    const Scene s = PlaneScene(z);
    r.SetScene(s);
    const SensorFrame f = sim.Capture(s.cameras[0], ro, 1009, 0);
    int n = 0;
    const double sd = InversePlaneStd(f, nullptr, 120, 80, 520, 280, &n);
    const double subpixel = sd * fb / (z * z);
    std::printf("intel_d415/2 z=%.1f m: sigma %.2f mm, fill %.1f %%, subpixel %.3f px (Intel 0.08)\n", z,
                sd * 1e3, 100.0 * n / (400 * 200), subpixel);
    EXPECT_GT(n, 0.9 * 400 * 200) << z;
    EXPECT_GT(subpixel, 0.032) << z;
    EXPECT_LT(subpixel, 0.2) << z;
  }
}

// intel_d415 at full resolution on a plane at 1 m tilted 10 deg about the camera x axis
// (the window sweeps ~5 px of disparity, every sub-pixel fraction): with the ZNCC sub-pixel
// stage sigma is within 15 % of Intel's RMS formula z^2 0.08 / (f b), RMS'd over the
// same pixels' exact z (SENSORS.md 7; OpenCV's own sub-pixel fit gives 2.3x).
TEST(SensorFidelity, IntelD415SubpixelFollowsIntelRms) {
  ModelLibrary lib;
  Renderer r(lib);
  const SensorPreset p = LoadSensorPreset("intel_d415");
  ASSERT_TRUE(p.stereo_matching && p.stereo_matching->subpixel == StereoMatchParams::Subpixel::kZnccParabola);
  const double z = 1.0, t = 10 * M_PI / 180, fb = 920.0 * 0.0545;
  Scene s = PlaneScene(z);
  s.cameras[0].world_from_cam = LookAt({0, -z * std::sin(t), z * std::cos(t)}, {0, 0, 0}, Eigen::Vector3d::UnitY());
  r.SetScene(s);
  RenderOptions ro;
  ro.color = false;
  const SensorFrame f = SensorSimulator(r, p).Capture(s.cameras[0], ro, 1002, 0);
  int n = 0;
  const int x0 = 340, y0 = 160, x1 = 940, y1 = 560;
  const double sd = InversePlaneStd(f, nullptr, x0, y0, x1, y1, &n);
  double e2 = 0;
  int ne = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const double ze = f.depth_exact.at<float>(y, x);
      if (!(ze > 0) || !(f.frame.image.depth.at<float>(y, x) > 0)) continue;
      e2 += std::pow(ze * ze * 0.08 / fb, 2);
      ++ne;
    }
  const double intel = std::sqrt(e2 / std::max(1, ne));
  std::printf("intel_d415 tilted 10 deg z=1 m: sigma %.3f mm, Intel %.3f mm, ratio %.3f, fill %.2f %%\n", sd * 1e3,
              intel * 1e3, sd / intel, 100.0 * n / ((x1 - x0) * (y1 - y0)));
  EXPECT_GT(n, 0.98 * (x1 - x0) * (y1 - y0));
  EXPECT_NEAR(sd / intel, 1.0, 0.15);
}

}  // namespace
}  // namespace testbed
