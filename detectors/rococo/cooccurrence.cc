#include "detectors/rococo/cooccurrence.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace testbed::rococo {

cv::Mat PixelFeatures(const cv::Mat& bgr) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  std::vector<cv::Mat> ch;
  cv::split(hsv, ch);
  cv::Mat v32, gx, gy, mag, lap;
  ch[2].convertTo(v32, CV_32F, 1.0 / 255);
  cv::Sobel(v32, gx, CV_32F, 1, 0, 3, 0.25);
  cv::Sobel(v32, gy, CV_32F, 0, 1, 3, 0.25);
  cv::magnitude(gx, gy, mag);
  cv::Laplacian(v32, lap, CV_32F, 3, 0.25);
  cv::Mat h, s;
  ch[0].convertTo(h, CV_32F, 1.0 / 180);
  ch[1].convertTo(s, CV_32F, 1.0 / 255);
  cv::Mat out;
  cv::merge(std::vector<cv::Mat>{h, s, v32, mag, lap}, out);
  return out;
}

ClusterSet LearnClusters(const cv::Mat& samples, int k, std::uint64_t seed, double radius_scale, double min_radius) {
  ClusterSet c;
  k = std::min(k, samples.rows);
  if (k < 1) return c;
  cv::Mat labels;
  cv::setRNGSeed(static_cast<int>(seed & 0x7fffffff));
  cv::kmeans(samples, k, labels, cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 1e-4), 2,
             cv::KMEANS_PP_CENTERS, c.centres);
  std::vector<double> sum(k, 0.0);
  std::vector<int> n(k, 0);
  for (int i = 0; i < samples.rows; ++i) {
    const int l = labels.at<int>(i);
    sum[l] += cv::norm(samples.row(i), c.centres.row(l), cv::NORM_L2SQR);
    ++n[l];
  }
  for (int l = 0; l < k; ++l)
    c.radius.push_back(static_cast<float>(std::max(min_radius, radius_scale * std::sqrt(n[l] ? sum[l] / n[l] : 0.0))));
  return c;
}

cv::Mat AssignClusters(const cv::Mat& features, const ClusterSet& c) {
  cv::Mat idx(features.size(), CV_8U, cv::Scalar(255));
  const int k = c.size();
  for (int y = 0; y < features.rows; ++y) {
    const cv::Vec<float, 5>* row = features.ptr<cv::Vec<float, 5>>(y);
    unsigned char* out = idx.ptr<unsigned char>(y);
    for (int x = 0; x < features.cols; ++x) {
      float best = 1e30f;
      int bi = -1;
      for (int j = 0; j < k; ++j) {
        const float* m = c.centres.ptr<float>(j);
        float d = 0;
        for (int q = 0; q < 5; ++q) d += (row[x][q] - m[q]) * (row[x][q] - m[q]);
        if (d < best) {
          best = d;
          bi = j;
        }
      }
      if (bi >= 0 && best <= c.radius[bi] * c.radius[bi]) out[x] = static_cast<unsigned char>(bi);
    }
  }
  return idx;
}

cv::Mat MaskedSamples(const cv::Mat& features, const cv::Mat& mask, int stride) {
  cv::Mat out(0, 5, CV_32F);
  for (int y = 0; y < features.rows; y += stride)
    for (int x = 0; x < features.cols; x += stride)
      if (mask.at<unsigned char>(y, x)) {
        const cv::Vec<float, 5>& f = features.at<cv::Vec<float, 5>>(y, x);
        out.push_back(cv::Mat(1, 5, CV_32F, const_cast<float*>(&f[0])).clone());
      }
  return out;
}

CooccurrenceIntegral::CooccurrenceIntegral(const cv::Mat& index_map, int clusters, const std::vector<int>& distances_px)
    : clusters_(clusters), w_(index_map.cols), h_(index_map.rows) {
  const int nd = static_cast<int>(distances_px.size());
  pair_bin_.assign(static_cast<std::size_t>(clusters * clusters), 0);
  int pairs = 0;
  for (int a = 0; a < clusters; ++a)
    for (int b = a; b < clusters; ++b) pair_bin_[a * clusters + b] = pair_bin_[b * clusters + a] = pairs++;
  bins_ = pairs * nd;
  // Offsets: 4 directions (0, 45, 90, 135 deg) per distance.
  std::vector<cv::Point> off;
  std::vector<int> dbin;
  for (int k = 0; k < nd; ++k) {
    const int d = distances_px[k];
    const int diag = std::max(1, static_cast<int>(std::lround(d / std::sqrt(2.0))));
    for (cv::Point p : {cv::Point(d, 0), cv::Point(diag, diag), cv::Point(0, d), cv::Point(-diag, diag)}) {
      off.push_back(p);
      dbin.push_back(k);
    }
  }
  directions_ = static_cast<int>(off.size()) / std::max(1, nd);
  const std::size_t stride = static_cast<std::size_t>(bins_);
  integral_.assign(static_cast<std::size_t>(h_ + 1) * (w_ + 1) * stride, 0);
  std::vector<std::int32_t> row(static_cast<std::size_t>(w_ + 1) * stride);
  for (int y = 0; y < h_; ++y) {
    std::fill(row.begin(), row.end(), 0);
    const unsigned char* ir = index_map.ptr<unsigned char>(y);
    for (int x = 0; x < w_; ++x) {
      if (ir[x] == 255) continue;
      for (std::size_t o = 0; o < off.size(); ++o) {
        const int x2 = x + off[o].x, y2 = y + off[o].y;
        if (x2 < 0 || x2 >= w_ || y2 >= h_) continue;
        const unsigned char c2 = index_map.at<unsigned char>(y2, x2);
        if (c2 == 255) continue;
        ++row[static_cast<std::size_t>(x + 1) * stride + pair_bin_[ir[x] * clusters_ + c2] * nd + dbin[o]];
      }
    }
    // Integral: I(y+1, x+1) = I(y, x+1) + rowprefix(x).
    std::int32_t* cur = &integral_[static_cast<std::size_t>(y + 1) * (w_ + 1) * stride];
    const std::int32_t* prev = &integral_[static_cast<std::size_t>(y) * (w_ + 1) * stride];
    for (int x = 1; x <= w_; ++x)
      for (std::size_t b = 0; b < stride; ++b) {
        row[x * stride + b] += row[(x - 1) * stride + b];
        cur[x * stride + b] = prev[x * stride + b] + row[x * stride + b];
      }
  }
}

std::vector<float> CooccurrenceIntegral::Window(cv::Rect r) const {
  r &= cv::Rect(0, 0, w_, h_);
  std::vector<float> h(static_cast<std::size_t>(bins_), 0.f);
  if (r.area() <= 0) return h;
  const std::size_t s = static_cast<std::size_t>(bins_), W = static_cast<std::size_t>(w_ + 1);
  const std::int32_t* a = &integral_[(static_cast<std::size_t>(r.y) * W + r.x) * s];
  const std::int32_t* b = &integral_[(static_cast<std::size_t>(r.y) * W + r.x + r.width) * s];
  const std::int32_t* c = &integral_[(static_cast<std::size_t>(r.y + r.height) * W + r.x) * s];
  const std::int32_t* d = &integral_[(static_cast<std::size_t>(r.y + r.height) * W + r.x + r.width) * s];
  const float norm = 1.0f / (static_cast<float>(r.area()) * directions_);
  const int nd = bins_ / std::max(1, static_cast<int>(clusters_ * (clusters_ + 1) / 2));
  for (std::size_t k = 0; k < s; ++k) h[k] = static_cast<float>(d[k] - b[k] - c[k] + a[k]) * norm / nd;
  return h;
}

double CooccurrenceIntegral::Intersection(cv::Rect r, const std::vector<float>& ref) const {
  r &= cv::Rect(0, 0, w_, h_);
  if (r.area() <= 0 || ref.size() != static_cast<std::size_t>(bins_)) return 0;
  const std::size_t s = static_cast<std::size_t>(bins_), W = static_cast<std::size_t>(w_ + 1);
  const std::int32_t* a = &integral_[(static_cast<std::size_t>(r.y) * W + r.x) * s];
  const std::int32_t* b = &integral_[(static_cast<std::size_t>(r.y) * W + r.x + r.width) * s];
  const std::int32_t* c = &integral_[(static_cast<std::size_t>(r.y + r.height) * W + r.x) * s];
  const std::int32_t* d = &integral_[(static_cast<std::size_t>(r.y + r.height) * W + r.x + r.width) * s];
  const int nd = bins_ / std::max(1, static_cast<int>(clusters_ * (clusters_ + 1) / 2));
  const float norm = 1.0f / (static_cast<float>(r.area()) * directions_ * nd);
  float sum = 0;
  for (std::size_t k = 0; k < s; ++k) {
    const float v = static_cast<float>(d[k] - b[k] - c[k] + a[k]) * norm;
    sum += v < ref[k] ? v : ref[k];
  }
  return sum;
}

double HistogramIntersection(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) s += std::min(a[i], b[i]);
  return s;
}

}  // namespace testbed::rococo
