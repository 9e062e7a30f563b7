// Colour motion blur (ColorCameraParams::motion_blur through SensorSimulator::Capture
// with a CameraMotion): a camera panning during the exposure spreads a box's vertical
// edge over the distance it moves in the image; off (or a static camera) leaves the bytes
// unchanged; sub-frame times; strict parsing of the new fields.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "models/primitives.h"
#include "models/procedural.h"
#include "sim/color_camera.h"
#include "sim/sensor.h"
#include "tests/sim/sensor_test_util.h"

namespace testbed {
namespace {

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  return true;
}

// A white 0.3 m box on a dark plane, seen from 1.3 m straight down (box top at 1.0 m).
struct EdgeWorld {
  ModelLibrary lib;
  Scene scene;
  EdgeWorld() {
    Model m = BuiltinModel(1, "white_box", "box", MakeBox(Eigen::Vector3f(0.3f, 0.3f, 0.3f)));
    Material mat;
    mat.base_color = {1.0f, 1.0f, 1.0f};
    m.mesh.materials = {mat};
    lib.Add(std::move(m));
    scene = sensor_test::BoxScene(1.3, 0.3f);
    scene.support.color = Eigen::Vector3f(0.1f, 0.1f, 0.1f);
  }
};

SensorPreset BlurPreset(const std::string& color_json) {
  return ParseSensorPreset(R"({"name": "blur", "type": "ideal", "color": )" + color_json + "}",
                           "blur.json");
}

// Pixels of row y whose green value lies strictly between the dark and the bright level
// (with a margin of `margin` levels), left half of the image.
int TransitionWidth(const cv::Mat& bgr, int y, int dark, int bright, int margin) {
  int n = 0;
  for (int x = 0; x < bgr.cols / 2; ++x) {
    const int g = bgr.at<cv::Vec3b>(y, x)[1];
    n += g > dark + margin && g < bright - margin;
  }
  return n;
}

TEST(SensorMotionBlur, PanSpreadsEdgeOverTheMotion) {
  EdgeWorld w;
  Renderer r(w.lib);
  r.SetScene(w.scene);
  const CameraSpec& cam = w.scene.cameras[0];
  const double z = 1.0, fx = cam.intrinsics.fx;
  const int n_sub = 16;
  const double exposure = 0.02;
  const SensorPreset blur = BlurPreset(
      R"({"mode": "none", "motion_blur": true, "exposure_s": 0.02, "motion_blur_subframes": 16,
          "motion_blur_jitter": false})");
  const SensorPreset sharp = BlurPreset(R"({"mode": "none"})");
  const SensorFrame ref = SensorSimulator(r, sharp).Capture(cam, RenderOptions{}, 1, 0);
  const cv::Mat& c0 = ref.frame.image.color;
  const int dark = c0.at<cv::Vec3b>(240, 20)[1], bright = c0.at<cv::Vec3b>(240, 320)[1];
  ASSERT_GT(bright - dark, 100);
  EXPECT_EQ(TransitionWidth(c0, 240, dark, bright, 2), 0);  // a hard edge without blur
  // Pan along the camera's x axis at several speeds: the box's edge moves by
  // fx v t / z px over the exposure; 16 sub-frames span 15/16 of it.
  const Eigen::Vector3d x_world = cam.world_from_cam.linear().col(0);
  for (double shift_px : {6.0, 14.0, 30.0}) {
    CameraMotion m;
    m.linear_mps_in_world = x_world * (shift_px * z / (fx * exposure));
    const SensorFrame f = SensorSimulator(r, blur).Capture(cam, RenderOptions{}, 1, 0, m);
    const double expected = shift_px * (n_sub - 1) / n_sub;
    for (int y : {200, 240, 280}) {
      const int width = TransitionWidth(f.frame.image.color, y, dark, bright, 2);
      EXPECT_NEAR(width, expected, 1.5) << "shift " << shift_px << " row " << y;
    }
    // Depth and ground truth are those of the capture time.
    EXPECT_TRUE(SameBytes(f.frame.image.depth, ref.frame.image.depth));
    EXPECT_EQ(f.frame.gt.instances[0].px_count_visib, ref.frame.gt.instances[0].px_count_visib);
    // The blur is centred on the sharp edge (the exposure is centred on the capture):
    // the pixel where half the exposure saw the box (half-way in linear light) is where
    // the sharp edge is.
    const double half = 255.0 * std::pow(0.5 * (std::pow(dark / 255.0, 2.2) +
                                                 std::pow(bright / 255.0, 2.2)), 1 / 2.2);
    double sum_sharp = 0, sum_blur = 0;
    for (int x = 0; x < 320; ++x) {
      sum_sharp += c0.at<cv::Vec3b>(240, x)[1] > half;
      sum_blur += f.frame.image.color.at<cv::Vec3b>(240, x)[1] > half;
    }
    EXPECT_NEAR(sum_blur, sum_sharp, 1.5) << shift_px;
  }
  // Jittered sub-frame times (the default): same spread, up to a pixel.
  const SensorPreset jit = BlurPreset(
      R"({"mode": "none", "motion_blur": true, "exposure_s": 0.02, "motion_blur_subframes": 16})");
  CameraMotion m;
  m.linear_mps_in_world = x_world * (20.0 * z / (fx * exposure));
  const SensorFrame j = SensorSimulator(r, jit).Capture(cam, RenderOptions{}, 1, 0, m);
  EXPECT_NEAR(TransitionWidth(j.frame.image.color, 240, dark, bright, 2), 20.0 * 15 / 16, 1.5);
}

TEST(SensorMotionBlur, OffOrStaticLeavesBytesUnchanged) {
  EdgeWorld w;
  Renderer r(w.lib);
  r.SetScene(w.scene);
  const CameraSpec& cam = w.scene.cameras[0];
  CameraMotion moving;
  moving.linear_mps_in_world = Eigen::Vector3d(0.5, 0, 0);
  moving.angular_radps_in_world = Eigen::Vector3d(0, 0, 0.3);
  const SensorPreset noisy = BlurPreset(R"({"mode": "gaussian", "sigma": 0.02})");
  const SensorPreset noisy_blur = BlurPreset(
      R"({"mode": "gaussian", "sigma": 0.02, "motion_blur": true, "exposure_s": 0.03})");
  const SensorFrame a = SensorSimulator(r, noisy).Capture(cam, RenderOptions{}, 4, 2);
  const SensorFrame b = SensorSimulator(r, noisy).Capture(cam, RenderOptions{}, 4, 2, moving);
  const SensorFrame c = SensorSimulator(r, noisy_blur).Capture(cam, RenderOptions{}, 4, 2);
  const SensorFrame d = SensorSimulator(r, noisy_blur).Capture(cam, RenderOptions{}, 4, 2, moving);
  EXPECT_TRUE(SameBytes(a.frame.image.color, b.frame.image.color));  // blur off: motion ignored
  EXPECT_TRUE(SameBytes(a.frame.image.color, c.frame.image.color));  // static camera
  EXPECT_FALSE(SameBytes(a.frame.image.color, d.frame.image.color));
  // Thread count does not change the blurred, noisy image.
  RenderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const SensorFrame e1 = SensorSimulator(r, noisy_blur).Capture(cam, one, 4, 2, moving);
  const SensorFrame e2 = SensorSimulator(r, noisy_blur).Capture(cam, two, 4, 2, moving);
  EXPECT_TRUE(SameBytes(e1.frame.image.color, e2.frame.image.color));
  EXPECT_TRUE(SameBytes(e1.frame.image.color, d.frame.image.color));
  // Away from the box's edges the blur changes nothing, so the noise there is the
  // unblurred image's noise (the blur has its own stream).
  int same = 0, total = 0;
  for (int y = 60; y < 100; ++y)
    for (int x = 20; x < 100; ++x) {
      ++total;
      same += a.frame.image.color.at<cv::Vec3b>(y, x) == d.frame.image.color.at<cv::Vec3b>(y, x);
    }
  EXPECT_GT(same, total * 9 / 10);
}

TEST(SensorMotionBlur, SubframeTimesAndParsing) {
  ColorCameraParams p;
  EXPECT_EQ(MotionBlurTimes(p, 1, 0, 0), std::vector<double>{0.0});  // off
  p.motion_blur = true;
  p.exposure_s = 0.04;
  p.motion_blur_subframes = 4;
  p.motion_blur_jitter = false;
  const std::vector<double> t = MotionBlurTimes(p, 1, 0, 0);
  ASSERT_EQ(t.size(), 4u);
  EXPECT_NEAR(t[0], -0.015, 1e-12);
  EXPECT_NEAR(t[3], 0.015, 1e-12);
  p.motion_blur_jitter = true;
  for (int f = 0; f < 20; ++f) {
    const std::vector<double> j = MotionBlurTimes(p, 1, f, 0);
    for (int k = 0; k < 4; ++k) {  // stratified: one time in each quarter of the exposure
      EXPECT_GE(j[k], -0.02 + 0.01 * k);
      EXPECT_LT(j[k], -0.02 + 0.01 * (k + 1));
    }
  }
  EXPECT_NE(MotionBlurTimes(p, 1, 0, 0)[0], MotionBlurTimes(p, 1, 1, 0)[0]);
  const auto message = [](const std::string& text) {
    try {
      ParseSensorPreset(R"({"type": "ideal", "color": )" + text + "}", "p.json");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"motion_blur": 1})").find("/color/motion_blur"), std::string::npos);
  EXPECT_NE(message(R"({"exposure_s": -1})").find("/color/exposure_s"), std::string::npos);
  EXPECT_NE(message(R"({"motion_blur_subframes": 0})").find("/color/motion_blur_subframes"),
            std::string::npos);
  EXPECT_NE(message(R"({"motion_blur_subframes": 2.5})").find("/color/motion_blur_subframes"),
            std::string::npos);
  EXPECT_NE(message(R"({"motion_blur_jitter": "yes"})").find("/color/motion_blur_jitter"),
            std::string::npos);
  EXPECT_EQ(message(R"({"motion_blur": true, "exposure_s": 0.02, "motion_blur_subframes": 4})"), "");
  // The ToF multipath fields are strict too.
  const auto tof = [](const std::string& text) {
    try {
      ParseSensorPreset(R"({"type": "tof", "tof": )" + text + "}", "p.json");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(tof(R"({"multipath": 1})").find("/tof/multipath"), std::string::npos);
  EXPECT_NE(tof(R"({"multipath_grid": 0})").find("/tof/multipath_grid"), std::string::npos);
  EXPECT_NE(tof(R"({"multipath_ambiguous_ratio": 0})").find("/tof/multipath_ambiguous_ratio"),
            std::string::npos);
  EXPECT_NE(tof(R"({"multipath_visibility": "no"})").find("/tof/multipath_visibility"),
            std::string::npos);
  EXPECT_EQ(tof(R"({"multipath": true, "multipath_grid": 4})"), "");
}

}  // namespace
}  // namespace testbed
