// PSNR / SSIM of the realism benchmark (sim/image_quality.h); no Blender needed.
#include "sim/image_quality.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/random.h"

namespace testbed {
namespace {

// A textured test picture: gradient, disc and stripes.
cv::Mat Picture() {
  cv::Mat img(96, 128, CV_8UC3);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x)
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(2 * x), static_cast<uchar>(2 * y),
                                          static_cast<uchar>((x / 4) % 2 ? 200 : 40));
  cv::circle(img, {64, 48}, 20, cv::Scalar(250, 250, 250), cv::FILLED);
  return img;
}

cv::Mat Noisy(const cv::Mat& img, double sigma, std::uint64_t seed) {
  RandomStream rng(seed);
  cv::Mat out = img.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        uchar& v = out.at<cv::Vec3b>(y, x)[c];
        v = cv::saturate_cast<uchar>(v + sigma * rng.Normal());
      }
  return out;
}

TEST(ImageQuality, SsimIsOneForItselfAndFallsWithNoise) {
  const cv::Mat a = Picture();
  EXPECT_DOUBLE_EQ(Ssim(a, a), 1.0);
  EXPECT_TRUE(std::isinf(Psnr(a, a)));
  const double s5 = Ssim(Noisy(a, 5, 1), a), s20 = Ssim(Noisy(a, 20, 1), a), s60 = Ssim(Noisy(a, 60, 1), a);
  EXPECT_LT(s5, 1.0);
  EXPECT_GT(s5, s20);
  EXPECT_GT(s20, s60);
  EXPECT_GT(s5, 0.8);
  EXPECT_LT(s60, 0.6);
  // Symmetric; a blur keeps the mean but loses structure; a constant shift of 10 grey levels
  // costs SSIM little (luminance term) and PSNR exactly 10 log10(255^2 / 100).
  const cv::Mat n = Noisy(a, 20, 2);
  EXPECT_NEAR(Ssim(n, a), Ssim(a, n), 1e-12);
  cv::Mat blurred;
  cv::GaussianBlur(a, blurred, cv::Size(9, 9), 3);
  EXPECT_LT(Ssim(blurred, a), 0.95);
  cv::Mat grey(64, 64, CV_8UC3, cv::Scalar(100, 100, 100)), brighter(64, 64, CV_8UC3, cv::Scalar(110, 110, 110));
  EXPECT_GT(Ssim(brighter, grey), 0.95);
  EXPECT_NEAR(Psnr(brighter, grey), 10 * std::log10(255.0 * 255.0 / 100.0), 1e-9);
}

TEST(ImageQuality, RejectsMismatchedImages) {
  const cv::Mat a = Picture();
  EXPECT_THROW(Ssim(a, a(cv::Rect(0, 0, 64, 48)).clone()), std::invalid_argument);
  cv::Mat grey;
  cv::cvtColor(a, grey, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(Psnr(a, grey), std::invalid_argument);
  EXPECT_GT(Ssim(grey, grey), 0.999);
}

}  // namespace
}  // namespace testbed
