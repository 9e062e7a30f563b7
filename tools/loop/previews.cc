#include "tools/loop/previews.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "sim/false_colour.h"

namespace testbed {

void WritePreviews(const Frame& frame, const std::filesystem::path& dir, const std::string& stem) {
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& suffix, const cv::Mat& img) {
    const std::filesystem::path p = dir / (stem + suffix);
    if (!cv::imwrite(p.string(), img)) throw std::runtime_error(p.string() + ": cannot write");
  };
  if (!frame.image.color.empty()) write("_rgb.png", frame.image.color);
  if (!frame.image.depth.empty()) write("_depth.png", ColourDepth(frame.image.depth));
  const cv::Mat& ids = frame.gt.instance_ids;
  if (!ids.empty()) {
    cv::Mat colour(ids.size(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int v = 0; v < ids.rows; ++v)
      for (int u = 0; u < ids.cols; ++u) {
        const uint16_t id = ids.at<uint16_t>(v, u);
        if (id) colour.at<cv::Vec3b>(v, u) = IdColour(id);
      }
    write("_ids.png", colour);
  }
}

}  // namespace testbed
