#pragma once
// PNG encoding for the dataset writer: the rows filtered with one PNG filter type and the
// whole image compressed in one call by libdeflate (a zlib stream), in the chunks IHDR,
// IDAT, IEND (CRC-32 from libdeflate). Several times faster than cv::imwrite, whose
// libpng path tries all five filters on every row and streams through zlib; the decoded
// pixels are the same (tests/sim/png_encode_test.cc decodes both with
// models/image_decode.h).
//
//   std::vector<std::uint8_t> bytes = EncodePng(mask, {1, PngFilter::kNone});
//   WritePngFile("mask/000000_000000.png", mask, {1, PngFilter::kNone});
//
// Thread-safe: each thread keeps its own compressors and scratch buffers (as large as the
// largest image it encoded: about 2x its raw size). Include only from .cc files.
#include <cstdint>
#include <filesystem>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace testbed {

// The PNG filter of every row (PNG spec 9.2). kNone suits binary masks and label images
// (runs of equal bytes); kUp / kSub / kPaeth smooth images (rgb, depth).
enum class PngFilter : std::uint8_t { kNone = 0, kSub = 1, kUp = 2, kAverage = 3, kPaeth = 4 };

struct PngEncodeOptions {
  // Deflate level with zlib's meaning (and the --png-level / cv::IMWRITE_PNG_COMPRESSION
  // scale): 0 stored (no compression), 1 fastest .. 9 smallest.
  int level = 1;
  PngFilter filter = PngFilter::kUp;
  // zlib's run-length strategy (Z_RLE: matches at distance 1 only) instead of libdeflate:
  // much faster on binary masks and label images, poor on photographs.
  bool run_length = false;
};

// PNG bytes of `image`: CV_8UC1 (gray), CV_8UC3 (BGR, written as RGB), CV_8UC4 (BGRA, as
// RGBA) or CV_16UC1 (gray, 16 bit). Throws std::invalid_argument on another type, an
// empty image or a level outside [0, 9].
std::vector<std::uint8_t> EncodePng(const cv::Mat& image, const PngEncodeOptions& options);

// EncodePng written to `file` in one write. Throws std::runtime_error naming the file when
// it cannot be written.
void WritePngFile(const std::filesystem::path& file, const cv::Mat& image,
                  const PngEncodeOptions& options);

}  // namespace testbed
