#include "sim/false_colour.h"

#include <algorithm>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "sim/sensor.h"

namespace testbed {

cv::Mat ColourDepth(const cv::Mat& depth_m, double* lo_m, double* hi_m) {
  if (depth_m.type() != CV_32F) throw std::invalid_argument("ColourDepth: depth must be CV_32F metres");
  double lo = 1e9, hi = 0;
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* row = depth_m.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      if (row[u] > 0) {
        lo = std::min(lo, double(row[u]));
        hi = std::max(hi, double(row[u]));
      }
    }
  }
  if (hi <= 0) lo = 0;
  cv::Mat u8(depth_m.size(), CV_8U, cv::Scalar(0));
  if (hi > lo) {
    for (int v = 0; v < depth_m.rows; ++v) {
      const float* row = depth_m.ptr<float>(v);
      for (int u = 0; u < depth_m.cols; ++u) {
        if (row[u] > 0) u8.at<uint8_t>(v, u) = static_cast<uint8_t>(1 + 254 * (hi - row[u]) / (hi - lo));
      }
    }
  }
  cv::Mat colour;
  cv::applyColorMap(u8, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), u8 == 0);
  if (lo_m) *lo_m = lo;
  if (hi_m) *hi_m = hi;
  return colour;
}

const std::array<cv::Vec3b, 9>& InvalidReasonColours() {
  static_assert(kNumDepthInvalid == 9, "one colour per DepthInvalid code");
  // BGR: valid, no_surface, out_of_range, projector_shadow, grazing_angle,
  // dark_or_specular, stereo_mismatch, edge_filter, multipath.
  static const std::array<cv::Vec3b, 9> colours = {
      cv::Vec3b(0, 0, 0),       cv::Vec3b(90, 90, 90),   cv::Vec3b(180, 119, 31), cv::Vec3b(189, 103, 148),
      cv::Vec3b(14, 127, 255),  cv::Vec3b(40, 39, 214),  cv::Vec3b(44, 160, 44),  cv::Vec3b(34, 189, 188),
      cv::Vec3b(207, 190, 23)};
  return colours;
}

cv::Mat ColourInvalidReasons(const cv::Mat& reasons) {
  if (reasons.type() != CV_8U) throw std::invalid_argument("ColourInvalidReasons: reasons must be CV_8U codes");
  const auto& colours = InvalidReasonColours();
  cv::Mat out(reasons.size(), CV_8UC4, cv::Scalar(0, 0, 0, 0));
  for (int v = 0; v < reasons.rows; ++v) {
    for (int u = 0; u < reasons.cols; ++u) {
      const uint8_t r = reasons.at<uint8_t>(v, u);
      if (r == 0) continue;
      const cv::Vec3b c = r < colours.size() ? colours[r] : cv::Vec3b(255, 255, 255);
      out.at<cv::Vec4b>(v, u) = cv::Vec4b(c[0], c[1], c[2], 255);
    }
  }
  return out;
}

cv::Vec3b IdColour(std::uint64_t id) {
  const uint64_t h = SplitMix64(id);
  return cv::Vec3b(64 + (h & 191), 64 + ((h >> 8) & 191), 64 + ((h >> 16) & 191));
}

}  // namespace testbed
