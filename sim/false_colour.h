#pragma once
// False-colour pictures of sensor layers for people to look at (previews, the dataset
// viewer): depth on the turbo colour map, invalid-depth reasons on a fixed palette,
// instance ids on hashed colours. Not ground truth: nothing reads these images back.
#include <array>
#include <cstdint>

#include <opencv2/core/mat.hpp>

namespace testbed {

// CV_32F metres -> CV_8UC3 BGR: near red, far blue (turbo over the valid range), black
// where depth <= 0. `lo_m` / `hi_m` (optional) receive the range drawn; 0 / 0 when no
// pixel is valid.
cv::Mat ColourDepth(const cv::Mat& depth_m, double* lo_m = nullptr, double* hi_m = nullptr);

// BGR colour of each DepthInvalid code (index = code; sim/sensor.h names them). Valid is
// transparent black in ColourInvalidReasons.
const std::array<cv::Vec3b, 9>& InvalidReasonColours();
// CV_8U DepthInvalid codes -> CV_8UC4 BGRA: each reason's colour, valid pixels alpha 0.
cv::Mat ColourInvalidReasons(const cv::Mat& reasons);

// A stable, well-saturated BGR colour for an instance or object id.
cv::Vec3b IdColour(std::uint64_t id);

}  // namespace testbed
