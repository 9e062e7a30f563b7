#pragma once
// Image files and in-memory image bytes decoded to cv::Mat, the one image reader of the
// project (textures, embedded glTF / assimp textures, BOP rgb / depth / masks).
//
// PNG goes through libpng directly, with the same transforms cv::imread applies for each
// flag (so the pixels equal cv::imread's), but with libpng's error and warning handlers
// replaced: a broken file is a std::runtime_error naming it and libpng's reason, and
// nothing is printed to stderr. Other formats (JPEG, ...) are decoded by OpenCV.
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
