// Colour camera model (sim/color_camera.h): Poisson-Gaussian noise statistics, keyed
// determinism (seed, thread count), the ISP's colour fidelity, strict parsing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/random.h"
#include "sim/color_camera.h"

namespace testbed {
namespace {

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

cv::Mat TestImage(int w, int h) {
  cv::Mat img(h, w, CV_8UC3);
  RandomStream rng(11);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at<cv::Vec3b>(y, x) = {static_cast<std::uint8_t>((x * 255) / w),
                                 static_cast<std::uint8_t>((y * 255) / h),
                                 static_cast<std::uint8_t>(rng.UniformInt(60, 200))};
  cv::GaussianBlur(img, img, {0, 0}, 2.0);
  return img;
}

// Variance against intensity of flat patches through the noise stage: a line with
// slope lambda_s and intercept lambda_r (Brooks et al. 2019).
TEST(ColorNoise, VarianceIsLinearInIntensity) {
  const double lambda_s = 1e-2;
  ColorCameraParams p;
  p.lambda_s = lambda_s;
  const NoiseLevels nl = DrawNoiseLevels(p, 1, 0, 0);
  EXPECT_DOUBLE_EQ(nl.lambda_s, lambda_s);
  const double lambda_r = std::exp(2.18 * std::log(lambda_s) + 1.20);
  EXPECT_NEAR(nl.lambda_r, lambda_r, 1e-12);
  std::vector<double> xs, vars;
  for (int i = 0; i <= 10; ++i) {
    const double x = 0.01 * i;
    cv::Mat patch(300, 300, CV_32F, cv::Scalar(x));
    const cv::Mat y = AddPoissonGaussianNoise(patch, nl.lambda_s, nl.lambda_r, HashKey({5, static_cast<std::uint64_t>(i)}));
    cv::Scalar mean, sd;
    cv::meanStdDev(y, mean, sd);
    EXPECT_NEAR(mean[0], x, 5e-4);
    xs.push_back(x);
    vars.push_back(sd[0] * sd[0]);
  }
  // Least squares line var = a x + b.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(xs.size());
  for (std::size_t i = 0; i < xs.size(); ++i) {
    sx += xs[i];
    sy += vars[i];
    sxx += xs[i] * xs[i];
    sxy += xs[i] * vars[i];
  }
  const double a = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double b = (sy - a * sx) / n;
  EXPECT_NEAR(a, lambda_s, 0.10 * lambda_s);
  EXPECT_NEAR(b, lambda_r, 0.20 * lambda_r);
}

TEST(ColorNoise, LogUniformLevelsPerFrame) {
  ColorCameraParams p;  // lambda_s = 0: drawn per frame
  double lo = 1, hi = 0;
  for (int f = 0; f < 200; ++f) {
    const NoiseLevels nl = DrawNoiseLevels(p, 3, f, 9);
    EXPECT_GE(nl.lambda_s, p.lambda_s_min);
    EXPECT_LE(nl.lambda_s, p.lambda_s_max);
    EXPECT_GT(nl.lambda_r, 0);
    lo = std::min(lo, nl.lambda_s);
    hi = std::max(hi, nl.lambda_s);
  }
  EXPECT_LT(lo, 3e-4);
  EXPECT_GT(hi, 5e-3);
  EXPECT_EQ(DrawNoiseLevels(p, 3, 7, 9).lambda_s, DrawNoiseLevels(p, 3, 7, 9).lambda_s);
}

TEST(ColorCamera, DeterministicPerSeedAndThreadCount) {
  const cv::Mat clean = TestImage(160, 120);
  for (const char* mode : {R"({"mode": "gaussian", "sigma": 0.03})",
                           R"({"mode": "pipeline", "lambda_s": 0.004, "vignetting": 0.5})"}) {
    const ColorCameraParams p = ParseColorCameraParams(mode, "rgb");
    const int old_threads = cv::getNumThreads();
    cv::setNumThreads(1);
    const cv::Mat a1 = SimulateColorCamera(clean, p, 42, 3, 1);
    cv::setNumThreads(2);
    const cv::Mat a2 = SimulateColorCamera(clean, p, 42, 3, 1);
    cv::setNumThreads(old_threads);
    const cv::Mat a3 = SimulateColorCamera(clean, p, 42, 3, 1);
    const cv::Mat b = SimulateColorCamera(clean, p, 43, 3, 1);
    const cv::Mat c = SimulateColorCamera(clean, p, 42, 4, 1);
    EXPECT_TRUE(SameBytes(a1, a2)) << mode;
    EXPECT_TRUE(SameBytes(a1, a3)) << mode;
    EXPECT_FALSE(SameBytes(a1, b)) << mode;
    EXPECT_FALSE(SameBytes(a1, c)) << mode;
    EXPECT_FALSE(SameBytes(a1, clean)) << mode;
  }
}

TEST(ColorCamera, PipelineKeepsColoursWithoutNoise) {
  const cv::Mat clean = TestImage(160, 120);
  ColorCameraParams p;
  p.mode = ColorCameraParams::Mode::kPipeline;
  p.lambda_s = 1e-9;  // practically noiseless
  p.bit_depth = 12;
  p.wb_gains = {2.0, 1.0, 1.6};
  p.color_matrix = {1.6, -0.4, -0.2, -0.3, 1.5, -0.2, 0.0, -0.5, 1.5};
  const cv::Mat out = SimulateColorCamera(clean, p, 1, 0, 0);
  ASSERT_EQ(out.type(), CV_8UC3);
  cv::Mat diff;
  cv::absdiff(out(cv::Rect(4, 4, 152, 112)), clean(cv::Rect(4, 4, 152, 112)), diff);
  const cv::Scalar mean = cv::mean(diff);
  for (int c = 0; c < 3; ++c) EXPECT_LT(mean[c], 1.5) << "channel " << c;
  // Pure red stays red (Bayer pattern code and channel order).
  const cv::Mat red(32, 32, CV_8UC3, cv::Scalar(0, 0, 200));
  const cv::Scalar m = cv::mean(SimulateColorCamera(red, p, 1, 0, 0));
  EXPECT_GT(m[2], 190);
  EXPECT_LT(m[0], 10);
  EXPECT_LT(m[1], 10);
}

TEST(ColorCamera, NoiseGrowsWithLambdaAndVignettingDarkensCorners) {
  const cv::Mat flat(120, 160, CV_8UC3, cv::Scalar(128, 128, 128));
  ColorCameraParams p;
  p.mode = ColorCameraParams::Mode::kPipeline;
  double prev = 0;
  for (double ls : {1e-4, 1e-3, 1e-2}) {
    p.lambda_s = ls;
    cv::Mat o;
    SimulateColorCamera(flat, p, 5, 0, 0).convertTo(o, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(o.reshape(1), mean, sd);
    EXPECT_GT(sd[0], prev);
    prev = sd[0];
  }
  p.lambda_s = 1e-9;
  p.vignetting = 1.0;
  const cv::Mat v = SimulateColorCamera(flat, p, 5, 0, 0);
  EXPECT_LT(v.at<cv::Vec3b>(2, 2)[1] + 5, v.at<cv::Vec3b>(60, 80)[1]);
}

TEST(ColorCamera, DefocusBlursOutOfFocusOnly) {
  cv::Mat img = TestImage(160, 120);
  RandomStream rng(2);
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) img.at<cv::Vec3b>(y, x)[1] = static_cast<std::uint8_t>(rng.UniformInt(0, 255));
  cv::Mat depth(120, 160, CV_32F, cv::Scalar(1.0f));
  depth(cv::Rect(80, 0, 80, 120)).setTo(0.3f);  // right half far out of focus
  ColorCameraParams p;
  p.mode = ColorCameraParams::Mode::kPipeline;
  p.lambda_s = 1e-9;
  p.defocus = true;
  p.focus_distance_m = 1.0;
  p.focal_length_mm = 8.0;
  p.f_number = 1.4;
  const cv::Mat out = SimulateColorCamera(img, depth, p, 1, 0, 0);
  p.defocus = false;
  const cv::Mat sharp = SimulateColorCamera(img, depth, p, 1, 0, 0);
  cv::Mat d;
  cv::absdiff(out, sharp, d);
  const double in_focus = cv::mean(d(cv::Rect(10, 10, 60, 100)))[1];
  const double blurred = cv::mean(d(cv::Rect(95, 10, 55, 100)))[1];
  EXPECT_LT(in_focus, 0.5);
  EXPECT_GT(blurred, 10);
}

TEST(ColorCamera, ParseIsStrict) {
  const ColorCameraParams p = ParseColorCameraParams(
      R"({"mode": "pipeline", "lambda_s": 0.001, "bit_depth": 12, "wb_gains": [2, 1, 1.5]})", "rgb");
  EXPECT_EQ(p.mode, ColorCameraParams::Mode::kPipeline);
  EXPECT_EQ(p.bit_depth, 12);
  EXPECT_EQ(p.wb_gains[2], 1.5);
  const auto message = [](const char* text) {
    try {
      ParseColorCameraParams(text, "rgb");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"nois": 1})").find("rgb: /nois: "), std::string::npos);
  EXPECT_NE(message(R"({"mode": "fancy"})").find("rgb: /mode: "), std::string::npos);
  EXPECT_NE(message(R"({"bit_depth": 16})").find("rgb: /bit_depth: "), std::string::npos);
  EXPECT_NE(message(R"({"wb_gains": [1, 2]})").find("rgb: /wb_gains: "), std::string::npos);
  EXPECT_NE(message(R"({"sigma": "big"})").find("rgb: /sigma: "), std::string::npos);
}

}  // namespace
}  // namespace testbed
