#include "tools/loop/previews.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/random.h"

namespace testbed {

void WritePreviews(const Frame& frame, const std::filesystem::path& dir, const std::string& stem) {
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& suffix, const cv::Mat& img) {
    const std::filesystem::path p = dir / (stem + suffix);
    if (!cv::imwrite(p.string(), img)) throw std::runtime_error(p.string() + ": cannot write");
  };
  if (!frame.image.color.empty()) write("_rgb.png", frame.image.color);
  const cv::Mat& depth = frame.image.depth;
  if (!depth.empty()) {
    double lo = 1e9, hi = 0;
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u) {
        const float z = depth.at<float>(v, u);
        if (z > 0) { lo = std::min(lo, double(z)); hi = std::max(hi, double(z)); }
      }
    cv::Mat u8(depth.size(), CV_8U, cv::Scalar(0));
    if (hi > lo)
      for (int v = 0; v < depth.rows; ++v)
        for (int u = 0; u < depth.cols; ++u) {
          const float z = depth.at<float>(v, u);
          if (z > 0) u8.at<uint8_t>(v, u) = static_cast<uint8_t>(1 + 254 * (hi - z) / (hi - lo));
        }
    cv::Mat colour;
    cv::applyColorMap(u8, colour, cv::COLORMAP_TURBO);
    colour.setTo(cv::Scalar(0, 0, 0), u8 == 0);
    write("_depth.png", colour);
  }
  const cv::Mat& ids = frame.gt.instance_ids;
  if (!ids.empty()) {
    cv::Mat colour(ids.size(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int v = 0; v < ids.rows; ++v)
      for (int u = 0; u < ids.cols; ++u) {
        const uint16_t id = ids.at<uint16_t>(v, u);
        if (!id) continue;
        const uint64_t h = SplitMix64(id);
        colour.at<cv::Vec3b>(v, u) = cv::Vec3b(64 + (h & 191), 64 + ((h >> 8) & 191), 64 + ((h >> 16) & 191));
      }
    write("_ids.png", colour);
  }
}

}  // namespace testbed
