#include "detectors/rococo/texture_shape.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace testbed::rococo {

std::array<float, 9> HaarTexture(const cv::Mat& gray_window) {
  cv::Mat a;
  cv::resize(gray_window, a, cv::Size(64, 64), 0, 0, cv::INTER_AREA);
  a.convertTo(a, CV_32F, 1.0 / 255);
  // Contrast normalised (mean 0.5): a brighter light scales every variance alike.
  const double mean = cv::mean(a)[0];
  if (mean > 1e-6) a *= 0.5 / mean;
  std::array<float, 9> t{};
  for (int level = 0; level < 3; ++level) {
    const int n = a.rows / 2;
    cv::Mat ll(n, n, CV_32F), bands[3] = {cv::Mat(n, n, CV_32F), cv::Mat(n, n, CV_32F), cv::Mat(n, n, CV_32F)};
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const float p = a.at<float>(2 * y, 2 * x), q = a.at<float>(2 * y, 2 * x + 1);
        const float r = a.at<float>(2 * y + 1, 2 * x), s = a.at<float>(2 * y + 1, 2 * x + 1);
        ll.at<float>(y, x) = 0.5f * (p + q + r + s);     // H A H^T
        bands[0].at<float>(y, x) = 0.5f * (p - q + r - s);  // H A G^T
        bands[1].at<float>(y, x) = 0.5f * (p + q - r - s);  // G A H^T
        bands[2].at<float>(y, x) = 0.5f * (p - q - r + s);  // G A G^T
      }
    for (int b = 0; b < 3; ++b) {
      cv::Scalar mean, sd;
      cv::meanStdDev(bands[b], mean, sd);
      t[static_cast<std::size_t>(level * 3 + b)] = static_cast<float>(sd[0] * sd[0]);
    }
    a = ll * 0.5f;  // keep the averages in [0, 1]
  }
  return t;
}

double TextureDistance(const std::array<float, 9>& a, const std::array<float, 9>& b) {
  double s = 0;
  for (std::size_t i = 0; i < 9; ++i) {
    const double d = std::log1p(1e3 * a[i]) - std::log1p(1e3 * b[i]);
    s += d * d;
  }
  return std::sqrt(s);
}

std::vector<float> DistanceHistogram(const OrganizedCloud& cloud, int u, int v, double radius_m, int bins,
                                     const fast3d::DepthScaleFunction& ds, int step_px) {
  if (!cloud.Valid(u, v)) return {};
  const Eigen::Vector3f c = cloud.Point(u, v);
  const int side = static_cast<int>(std::ceil(1000.0 * radius_m / ds.MmPerPixel(1000.0 * c.z())));
  const int h = std::max(1, side), step = std::max(1, step_px);
  std::vector<float> hist(static_cast<std::size_t>(bins), 0.f);
  int n = 0;
  for (int y = std::max(0, v - h); y <= std::min(cloud.height - 1, v + h); y += step)
    for (int x = std::max(0, u - h); x <= std::min(cloud.width - 1, u + h); x += step) {
      if (!cloud.Valid(x, y) || (x == u && y == v)) continue;
      const double d = (cloud.Point(x, y) - c).norm();
      if (d > radius_m) continue;
      ++hist[static_cast<std::size_t>(std::min(bins - 1, static_cast<int>(d / radius_m * bins)))];
      ++n;
    }
  if (n < 4) return {};
  for (float& b : hist) b /= static_cast<float>(n);
  return hist;
}

int Vocabulary::Nearest(const std::vector<float>& h) const {
  int best = -1;
  double bd = 1e30;
  for (int i = 0; i < words.rows; ++i) {
    double d = 0;
    for (int k = 0; k < words.cols; ++k) d += (words.at<float>(i, k) - h[static_cast<std::size_t>(k)]) *
                                              (words.at<float>(i, k) - h[static_cast<std::size_t>(k)]);
    if (d < bd) {
      bd = d;
      best = i;
    }
  }
  return best;
}

Vocabulary LearnVocabulary(const cv::Mat& histograms, int size, std::uint64_t seed) {
  Vocabulary v;
  const int k = std::min(size, histograms.rows);
  if (k < 1) return v;
  cv::Mat labels;
  cv::setRNGSeed(static_cast<int>(seed & 0x7fffffff));
  cv::kmeans(histograms, k, labels, cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-5), 2,
             cv::KMEANS_PP_CENTERS, v.words);
  return v;
}

std::vector<float> Phrase(const OrganizedCloud& cloud, const cv::Mat& mask, cv::Rect region, int stride,
                          double centre_z, double band_m, double radius_m, int bins,
                          const fast3d::DepthScaleFunction& ds, const Vocabulary& voc, cv::Mat* raw,
                          int word_step_px) {
  region &= cv::Rect(0, 0, cloud.width, cloud.height);
  std::vector<float> phrase(static_cast<std::size_t>(std::max(1, voc.words.rows)), 0.f);
  int n = 0;
  for (int y = region.y; y < region.y + region.height; y += stride)
    for (int x = region.x; x < region.x + region.width; x += stride) {
      if (!mask.empty() && !mask.at<unsigned char>(y, x)) continue;
      if (!cloud.Valid(x, y) || (centre_z > 0 && std::abs(cloud.Point(x, y).z() - centre_z) > band_m)) continue;
      const std::vector<float> h = DistanceHistogram(cloud, x, y, radius_m, bins, ds, word_step_px);
      if (h.empty()) continue;
      if (raw) raw->push_back(cv::Mat(1, bins, CV_32F, const_cast<float*>(h.data())).clone());
      if (voc.words.empty()) continue;
      ++phrase[static_cast<std::size_t>(voc.Nearest(h))];
      ++n;
    }
  if (n == 0) return {};
  for (float& p : phrase) p /= static_cast<float>(n);
  return phrase;
}

}  // namespace testbed::rococo
