#pragma once
// Image files and in-memory image bytes decoded to cv::Mat, the one image reader of the
// project (textures, embedded glTF / assimp textures, BOP rgb / depth / masks).
//
// PNG goes through libpng directly, with the same transforms cv::imread applies for each
// flag (so the pixels equal cv::imread's), but with libpng's error and warning handlers
// replaced: a broken file is a std::runtime_error naming it and libpng's reason, and
// nothing is printed to stderr. JPEG likewise goes through libjpeg with OpenCV's parameters
// and a silent error manager; a warning on corrupt or truncated data is an error too (imread
// printed it and returned filler rows). Other formats, CMYK JPEGs and IMREAD_REDUCED_* reads
// are decoded by OpenCV. PNG and JPEG images beyond core/limits.h (16384 px a side,
// 8192 x 8192 pixels) are refused before their pixels are allocated.
//
//   cv::Mat depth = ReadImageFile("test/000000/depth/000000.png", cv::IMREAD_ANYDEPTH);
//
// Include only from .cc files (it includes OpenCV's core header).
#include <cstddef>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace testbed {

// Decodes `size` bytes with cv::imread's `flags` (cv::IMREAD_*). Throws
// std::runtime_error "SOURCE: cannot decode image (REASON)" when they are not an image.
cv::Mat DecodeImage(const unsigned char* data, std::size_t size, int flags, const std::string& source);

// The file's bytes through DecodeImage; "FILE: cannot read image" when it cannot be read.
cv::Mat ReadImageFile(const std::filesystem::path& file, int flags);

}  // namespace testbed
