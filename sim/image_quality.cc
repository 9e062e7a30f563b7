// PSNR and SSIM (sim/image_quality.h).
#include "sim/image_quality.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace testbed {
namespace {

void Check(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || a.size() != b.size() || a.type() != b.type() || a.depth() != CV_8U) {
    throw std::invalid_argument("image quality: need two non-empty 8-bit images of equal size and type");
  }
}

}  // namespace

double Psnr(const cv::Mat& image, const cv::Mat& reference) {
  Check(image, reference);
  cv::Mat d;
  cv::absdiff(image, reference, d);
  d.convertTo(d, CV_64F);
  const cv::Scalar s = cv::sum(d.mul(d));
  const double sse = s[0] + s[1] + s[2] + s[3];
  if (sse <= 0) return std::numeric_limits<double>::infinity();
  const double mse = sse / (static_cast<double>(image.total()) * image.channels());
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

double Ssim(const cv::Mat& image, const cv::Mat& reference) {
  Check(image, reference);
  const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
  std::vector<cv::Mat> xa, ya;
  cv::split(image, xa);
  cv::split(reference, ya);
  double total = 0;
  for (std::size_t c = 0; c < xa.size(); ++c) {
    cv::Mat x, y;
    xa[c].convertTo(x, CV_64F);
    ya[c].convertTo(y, CV_64F);
    const auto blur = [](const cv::Mat& m) {
      cv::Mat out;
      cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REPLICATE);
      return out;
    };
    const cv::Mat mx = blur(x), my = blur(y);
    const cv::Mat sxx = blur(x.mul(x)) - mx.mul(mx);
    const cv::Mat syy = blur(y.mul(y)) - my.mul(my);
    const cv::Mat sxy = blur(x.mul(y)) - mx.mul(my);
    const cv::Mat num = (2 * mx.mul(my) + c1).mul(2 * sxy + c2);
    const cv::Mat den = (mx.mul(mx) + my.mul(my) + c1).mul(sxx + syy + c2);
    cv::Mat map;
    cv::divide(num, den, map);
    total += cv::mean(map)[0];
  }
  return total / static_cast<double>(xa.size());
}

}  // namespace testbed
