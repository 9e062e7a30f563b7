#include "detectors/edgelets/depth_regions.h"

#include <algorithm>

#include <opencv2/imgproc.hpp>

namespace testbed::edgelets {

cv::Mat BackgroundDepth(const std::vector<Capture>& frames) {
  if (frames.empty() || frames[0].Image(0).depth.empty()) return {};
  const cv::Mat& d0 = frames[0].Image(0).depth;
  cv::Mat bg(d0.size(), CV_32F, cv::Scalar(0));
  std::vector<float> values;
  for (int v = 0; v < d0.rows; ++v) {
    for (int u = 0; u < d0.cols; ++u) {
      values.clear();
      for (const Capture& f : frames) {
        const float z = f.Image(0).depth.at<float>(v, u);
        if (z > 0) values.push_back(z);
      }
      if (values.empty()) continue;
      std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
      bg.at<float>(v, u) = values[values.size() / 2];
    }
  }
  return bg;
}

ForegroundRegions FindForegroundRegions(const cv::Mat& depth, const cv::Mat& background, const RegionOptions& o) {
  ForegroundRegions r;
  r.mask = cv::Mat(depth.size(), CV_8U, cv::Scalar(0));
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u);
      if (!(z > 0)) continue;
      const float b = background.empty() ? 0.f : background.at<float>(v, u);
      // Unknown background (no valid depth when empty): anything measured now is new.
      if (!(b > 0) || z < b - (o.min_diff_m + o.rel_diff * b)) r.mask.at<unsigned char>(v, u) = 255;
    }
  }
  if (o.open_px > 0) {
    const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.open_px + 1, 2 * o.open_px + 1));
    cv::morphologyEx(r.mask, r.mask, cv::MORPH_OPEN, k);
  }
  cv::Mat stats, centroids, labels;
  const int n = cv::connectedComponentsWithStats(r.mask, labels, stats, centroids, 8, CV_32S);
  // Renumber the kept components 1..K in label order.
  std::vector<int> remap(n, 0);
  for (int k = 1; k < n; ++k) {
    if (stats.at<int>(k, cv::CC_STAT_AREA) < o.min_area_px) continue;
    remap[k] = static_cast<int>(r.boxes.size()) + 1;
    cv::Rect b(stats.at<int>(k, cv::CC_STAT_LEFT), stats.at<int>(k, cv::CC_STAT_TOP), stats.at<int>(k, cv::CC_STAT_WIDTH),
               stats.at<int>(k, cv::CC_STAT_HEIGHT));
    b.x -= o.margin_px, b.y -= o.margin_px, b.width += 2 * o.margin_px, b.height += 2 * o.margin_px;
    r.boxes.push_back(b & cv::Rect(0, 0, depth.cols, depth.rows));
    r.areas.push_back(stats.at<int>(k, cv::CC_STAT_AREA));
  }
  r.labels = cv::Mat(depth.size(), CV_32S, cv::Scalar(0));
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) r.labels.at<int>(v, u) = remap[labels.at<int>(v, u)];
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u)
      if (r.labels.at<int>(v, u) == 0) r.mask.at<unsigned char>(v, u) = 0;
  return r;
}

}  // namespace testbed::edgelets
