#include "detectors/edgelets/constellation.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/random.h"

namespace testbed::edgelets {

std::vector<Edgelet> ExtractEdgelets(const cv::Mat& gray, const EdgeletOptions& options, const cv::Mat& mask) {
  std::vector<Edgelet> out;
  if (gray.empty()) return out;
  cv::Ptr<cv::LineSegmentDetector> lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_STD, options.lsd_scale);
  std::vector<cv::Vec4f> lines;
  lsd->detect(gray, lines);
  for (const cv::Vec4f& l : lines) {
    const double dx = l[2] - l[0], dy = l[3] - l[1];
    const double len = std::hypot(dx, dy);
    if (len < options.min_segment_px) continue;
    const int pieces = std::max(1, static_cast<int>(std::ceil(len / options.max_length_px)));
    if (options.min_contrast > 0 &&
        SegmentContrast(gray, l[0], l[1], l[2], l[3], pieces, options.contrast_offset_px) < options.min_contrast)
      continue;
    const float ori = static_cast<float>(WrapPi(std::atan2(dy, dx)));
    for (int k = 0; k < pieces; ++k) {
      const double t = (k + 0.5) / pieces;
      Edgelet e{static_cast<float>(l[0] + t * dx), static_cast<float>(l[1] + t * dy), ori};
      const int u = static_cast<int>(std::lround(e.x)), v = static_cast<int>(std::lround(e.y));
      if (u < 0 || v < 0 || u >= gray.cols || v >= gray.rows) continue;
      if (!mask.empty() && mask.at<unsigned char>(v, u) == 0) continue;
      out.push_back(e);
    }
  }
  return out;
}

double SegmentContrast(const cv::Mat& gray, double x0, double y0, double x1, double y1, int samples,
                       double offset_px) {
  const double dx = x1 - x0, dy = y1 - y0, len = std::hypot(dx, dy);
  if (len <= 0 || samples < 1) return 0;
  const double nx = -dy / len * offset_px, ny = dx / len * offset_px;
  double sum = 0;
  int count = 0;
  for (int k = 0; k < samples; ++k) {
    const double t = (k + 0.5) / samples, x = x0 + t * dx, y = y0 + t * dy;
    const int ua = static_cast<int>(std::lround(x + nx)), va = static_cast<int>(std::lround(y + ny));
    const int ub = static_cast<int>(std::lround(x - nx)), vb = static_cast<int>(std::lround(y - ny));
    if (std::min({ua, ub, va, vb}) < 0 || std::max(ua, ub) >= gray.cols || std::max(va, vb) >= gray.rows) continue;
    sum += std::abs(int(gray.at<unsigned char>(va, ua)) - int(gray.at<unsigned char>(vb, ub)));
    ++count;
  }
  return count > 0 ? sum / count : 0;
}

double WrapTwoPi(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : (a >= 2 * kPi ? 0.0 : a);
}
double WrapPi(double a) {
  a = std::fmod(a, kPi);
  return a < 0 ? a + kPi : (a >= kPi ? 0.0 : a);
}
double WrapSigned(double a) {
  a = WrapTwoPi(a);
  return a > kPi ? a - 2 * kPi : a;
}
double OrientationDiff(double a, double b) {
  const double d = WrapPi(a - b);
  return std::min(d, kPi - d);
}

Path RandomPath(int n, double min_turn_rad, std::uint64_t key) {
  Path p;
  p.n = n;
  p.theta[0] = kPi * UniformFromKey(HashKey({key, 0}));
  for (int i = 1; i < n - 1; ++i) {
    const double mag = min_turn_rad + (kPi - 2 * min_turn_rad) * UniformFromKey(HashKey({key, 2ull * i}));
    const bool neg = UniformFromKey(HashKey({key, 2ull * i + 1})) < 0.5;
    p.theta[i] = neg ? -mag : mag;
  }
  return p;
}

int StepDims(const Edgelet* t, int k, double* out) {
  out[0] = WrapPi(double(t[k].ori) - double(t[k - 1].ori));
  if (k < 2) return 1;
  const double a = std::hypot(t[k - 1].x - t[k - 2].x, t[k - 1].y - t[k - 2].y);
  const double b = std::hypot(t[k].x - t[k - 1].x, t[k].y - t[k - 1].y);
  out[1] = std::log(std::max(b, 1e-6) / std::max(a, 1e-6));
  return 2;
}

int Descriptor(const std::vector<Edgelet>& edgelets, const int* idx, int n, double* out) {
  std::array<Edgelet, kMaxEdgelets> t;
  for (int i = 0; i < n; ++i) t[i] = edgelets[idx[i]];
  int d = 0;
  for (int k = 1; k < n; ++k) d += StepDims(t.data(), k, out + d);
  return d;
}

NeighbourIndex::NeighbourIndex(const std::vector<Edgelet>& edgelets, double min_link_px, double max_link_px)
    : edgelets_(edgelets), min_link_px_(min_link_px), max_link_px_(max_link_px) {
  cell_px_ = std::max(8, static_cast<int>(max_link_px / 4));
  float max_x = 0, max_y = 0;
  for (const Edgelet& e : edgelets) max_x = std::max(max_x, e.x), max_y = std::max(max_y, e.y);
  grid_w_ = static_cast<int>(max_x) / cell_px_ + 1;
  grid_h_ = static_cast<int>(max_y) / cell_px_ + 1;
  grid_.assign(static_cast<std::size_t>(grid_w_) * grid_h_, {});
  for (int i = 0; i < static_cast<int>(edgelets.size()); ++i) {
    const int gx = std::max(0, static_cast<int>(edgelets[i].x) / cell_px_);
    const int gy = std::max(0, static_cast<int>(edgelets[i].y) / cell_px_);
    grid_[static_cast<std::size_t>(gy) * grid_w_ + gx].push_back(i);
  }
  rows_.resize(edgelets.size());
  built_.assign(edgelets.size(), 0);
}

const std::vector<NeighbourIndex::Entry>& NeighbourIndex::Row(int i) {
  if (built_[i]) return rows_[i];
  built_[i] = 1;
  const Edgelet& a = edgelets_[i];
  const int r = static_cast<int>(std::ceil(max_link_px_ / cell_px_));
  const int gx = static_cast<int>(a.x) / cell_px_, gy = static_cast<int>(a.y) / cell_px_;
  std::vector<Entry>& row = rows_[i];
  const double min2 = min_link_px_ * min_link_px_, max2 = max_link_px_ * max_link_px_;
  for (int y = std::max(0, gy - r); y <= std::min(grid_h_ - 1, gy + r); ++y) {
    for (int x = std::max(0, gx - r); x <= std::min(grid_w_ - 1, gx + r); ++x) {
      for (int j : grid_[static_cast<std::size_t>(y) * grid_w_ + x]) {
        const double dx = edgelets_[j].x - a.x, dy = edgelets_[j].y - a.y;
        const double d2 = dx * dx + dy * dy;
        if (j == i || d2 < min2 || d2 > max2) continue;
        row.push_back({static_cast<float>(WrapTwoPi(std::atan2(dy, dx))), j});
      }
    }
  }
  std::sort(row.begin(), row.end(), [](const Entry& p, const Entry& q) { return p.dir < q.dir || (p.dir == q.dir && p.j < q.j); });
  return row;
}

int NeighbourIndex::Cone(int i, double dir, double tol, std::vector<int>* out) {
  out->clear();
  const std::vector<Entry>& row = Row(i);
  dir = WrapTwoPi(dir);
  std::vector<std::pair<double, int>> hits;
  int examined = 0;
  auto scan = [&](double lo, double hi) {
    auto it = std::lower_bound(row.begin(), row.end(), lo, [](const Entry& e, double v) { return e.dir < v; });
    for (; it != row.end() && it->dir <= hi; ++it) {
      ++examined;
      hits.push_back({std::abs(WrapSigned(it->dir - dir)), it->j});
    }
  };
  const double lo = dir - tol, hi = dir + tol;
  if (lo < 0) {
    scan(0, hi);
    scan(lo + 2 * kPi, 2 * kPi);
  } else if (hi >= 2 * kPi) {
    scan(lo, 2 * kPi);
    scan(0, hi - 2 * kPi);
  } else {
    scan(lo, hi);
  }
  std::sort(hits.begin(), hits.end());
  for (const auto& h : hits) out->push_back(h.second);
  return examined + static_cast<int>(std::log2(row.size() + 1.0));
}

}  // namespace testbed::edgelets
