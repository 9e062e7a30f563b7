// PNG through libpng with quiet error handlers, the rest through OpenCV (image_decode.h).
// The transforms follow OpenCV 4.6's PngDecoder (modules/imgcodecs/src/grfmt_png.cpp) and
// imread's choice of the output type from the flags, so pixels are cv::imread's.
#include "models/image_decode.h"

#include <png.h>

#include <csetjmp>
#include <cstring>
#include <fstream>
#include <algorithm>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace testbed {
namespace {

struct PngSource {
  const unsigned char* data;
  std::size_t size;
  std::size_t pos;
  std::string error;  // libpng's reason, set before its longjmp
};

void OnPngError(png_structp png, png_const_charp message) {
  static_cast<PngSource*>(png_get_error_ptr(png))->error = message ? message : "libpng error";
  png_longjmp(png, 1);
}

void OnPngWarning(png_structp, png_const_charp) {}  // benign (e.g. a bad iCCP chunk): not printed

void ReadPngBytes(png_structp png, png_bytep out, png_size_t n) {
  auto* s = static_cast<PngSource*>(png_get_io_ptr(png));
  if (s->size - s->pos < n) png_error(png, "the data ends early (truncated)");
  std::memcpy(out, s->data + s->pos, n);
  s->pos += n;
}

// The type cv::imread gives a PNG of this colour type, bit depth and transparency.
int OutputType(int color_type, int bit_depth, bool has_trns, int flags) {
  int channels = 1;
  if (color_type == PNG_COLOR_TYPE_RGB || color_type == PNG_COLOR_TYPE_PALETTE) channels = has_trns ? 4 : 3;
  if (color_type == PNG_COLOR_TYPE_GRAY_ALPHA || color_type == PNG_COLOR_TYPE_RGB_ALPHA) channels = 4;
  int depth = bit_depth == 16 ? CV_16U : CV_8U;
  if (flags == cv::IMREAD_UNCHANGED) return CV_MAKETYPE(depth, channels);
  if ((flags & cv::IMREAD_ANYDEPTH) == 0) depth = CV_8U;
  const bool color = (flags & cv::IMREAD_COLOR) != 0 || ((flags & cv::IMREAD_ANYCOLOR) != 0 && channels > 1);
  return CV_MAKETYPE(depth, color ? 3 : 1);
}

// libpng's transforms that make its rows the layout of `type`.
void SetTransforms(png_structp png, int color_type, int bit_depth, int type) {
  const int channels = CV_MAT_CN(type);
  if (CV_MAT_DEPTH(type) == CV_8U && bit_depth == 16) png_set_strip_16(png);
  else if (bit_depth == 16) png_set_swap(png);  // PNG is big-endian; x86 is not
  if (channels < 4) png_set_strip_alpha(png);
  else png_set_tRNS_to_alpha(png);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) == 0 && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if ((color_type & PNG_COLOR_MASK_COLOR) != 0 && channels > 1) png_set_bgr(png);
  else if (channels > 1) png_set_gray_to_rgb(png);
  else png_set_rgb_to_gray(png, 1, 0.299, 0.587);
  png_set_interlace_handling(png);
}

// Decodes into `out`; false with src->error set on a libpng error. No C++ object with a
// destructor lives between setjmp and the calls that may longjmp back to it.
bool DecodePngInto(PngSource* src, int flags, cv::Mat* out) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, src, OnPngError, OnPngWarning);
  if (!png) {
    src->error = "out of memory";
    return false;
  }
  png_infop info = png_create_info_struct(png);
  std::vector<png_bytep>* rows = new std::vector<png_bytep>();
  bool ok = false;
  if (info && setjmp(png_jmpbuf(png)) == 0) {
    png_set_read_fn(png, src, ReadPngBytes);
    png_read_info(png, info);
    const int color_type = png_get_color_type(png, info), bit_depth = png_get_bit_depth(png, info);
    const bool has_trns = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
    const int type = OutputType(color_type, bit_depth, has_trns, flags);
    SetTransforms(png, color_type, bit_depth, type);
    png_read_update_info(png, info);
    out->create(static_cast<int>(png_get_image_height(png, info)), static_cast<int>(png_get_image_width(png, info)),
                type);
    rows->resize(static_cast<std::size_t>(out->rows));
    for (int y = 0; y < out->rows; ++y) (*rows)[static_cast<std::size_t>(y)] = out->ptr(y);
    png_read_image(png, rows->data());
    png_read_end(png, nullptr);
    ok = true;
  }
  delete rows;
  png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
  return ok;
}

}  // namespace

cv::Mat DecodeImage(const unsigned char* data, std::size_t size, int flags, const std::string& source) {
  static const unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (size >= 8 && std::memcmp(data, kPngSignature, 8) == 0) {
    PngSource src{data, size, 0, ""};
    cv::Mat out;
    if (!DecodePngInto(&src, flags, &out)) {
      throw std::runtime_error(source + ": cannot decode image (PNG: " + src.error + ")");
    }
    return out;
  }
  cv::Mat img;
  if (size > 0) {
    const cv::Mat buf(1, static_cast<int>(size), CV_8U, const_cast<unsigned char*>(data));
    img = cv::imdecode(buf, flags);
  }
  if (img.empty()) throw std::runtime_error(source + ": cannot decode image (not a PNG, JPEG or other known format)");
  return img;
}

cv::Mat ReadImageFile(const std::filesystem::path& file, int flags) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(file.string() + ": cannot read image");
  const std::streamoff size = in.tellg();
  std::vector<unsigned char> bytes(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)));
  in.seekg(0);
  if (size < 0 || !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    throw std::runtime_error(file.string() + ": cannot read image");
  }
  return DecodeImage(bytes.data(), bytes.size(), flags, file.string());
}

}  // namespace testbed
