// PNG through libpng with quiet error handlers, the rest through OpenCV (image_decode.h).
// The transforms follow OpenCV 4.6's PngDecoder (modules/imgcodecs/src/grfmt_png.cpp) and
// imread's choice of the output type from the flags, so pixels are cv::imread's.
#include "models/image_decode.h"

#include <png.h>
// jpeglib.h needs size_t and FILE declared first.
#include <cstdio>
#include <jpeglib.h>

#include <csetjmp>
#include <cstring>
#include <fstream>
#include <algorithm>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/limits.h"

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

// "W x H is above the limit" for an image beyond core/limits.h, else empty.
std::string SizeProblem(unsigned long long w, unsigned long long h) {
  if (w <= static_cast<unsigned long long>(limits::kMaxImageSide) &&
      h <= static_cast<unsigned long long>(limits::kMaxImageSide) &&
      w * h <= static_cast<unsigned long long>(limits::kMaxImagePixels))
    return "";
  return std::to_string(w) + " x " + std::to_string(h) + " pixels, above the limit of " +
         std::to_string(limits::kMaxImageSide) + " a side and 8192 x 8192 in all";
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
    const std::string big = SizeProblem(png_get_image_width(png, info), png_get_image_height(png, info));
    if (!big.empty()) {
      src->error = big;
      png_longjmp(png, 1);
    }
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

// ---------------------------------------------------------------------------------------
// JPEG through libjpeg(-turbo), the library OpenCV 4.6's JpegDecoder uses, with its
// parameters (grfmt_jpeg.cpp: JCS_EXT_BGR for colour, JCS_GRAYSCALE for grey) and its EXIF
// orientation, so pixels are cv::imread's; and an error manager that prints nothing:
// libjpeg's warnings on corrupt data ("Corrupt JPEG data: ...", "Premature end of JPEG
// file") went to stderr, and imread returned the image with filler rows. Here they are an
// error. 4-component (CMYK) and reduced-size reads are left to cv::imdecode.
struct QuietJpegError {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void OnJpegError(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<QuietJpegError*>(cinfo->err);
  e->pub.format_message(cinfo, e->message);
  std::longjmp(e->jump, 1);
}
// A warning (corrupt data, a premature end: the rest of the image would be filler) is an
// error too; traces are ignored. Nothing is printed.
void OnJpegEmit(j_common_ptr cinfo, int level) {
  if (level < 0) OnJpegError(cinfo);
}
void OnJpegOutput(j_common_ptr) {}

// The EXIF orientation (1..8) in an APP1 marker, 1 when there is none (TIFF IFD0 tag 0x0112).
int ExifOrientation(const jpeg_decompress_struct& cinfo) {
  for (jpeg_saved_marker_ptr m = cinfo.marker_list; m; m = m->next) {
    if (m->marker != JPEG_APP0 + 1 || m->data_length < 14 || std::memcmp(m->data, "Exif\0\0", 6) != 0) continue;
    const unsigned char* t = m->data + 6;
    const std::size_t n = m->data_length - 6;
    const bool le = t[0] == 'I';
    auto u16 = [&](std::size_t at) { return at + 2 > n ? 0u : le ? t[at] | (t[at + 1] << 8u) : (t[at] << 8u) | t[at + 1]; };
    auto u32 = [&](std::size_t at) { return at + 4 > n ? 0ul : (static_cast<unsigned long>(u16(le ? at + 2 : at)) << 16) | u16(le ? at : at + 2); };
    const std::size_t ifd = u32(4);
    const unsigned count = u16(ifd);
    for (unsigned k = 0; k < count; ++k) {
      const std::size_t e = ifd + 2 + 12 * static_cast<std::size_t>(k);
      if (u16(e) == 0x0112) {
        const unsigned o = u16(e + 8);
        return o >= 1 && o <= 8 ? static_cast<int>(o) : 1;
      }
    }
  }
  return 1;
}

// OpenCV's ApplyExifOrientation (loadsave.cpp).
void ApplyOrientation(int orientation, cv::Mat* img) {
  switch (orientation) {
    case 2: cv::flip(*img, *img, 1); break;
    case 3: cv::flip(*img, *img, -1); break;
    case 4: cv::flip(*img, *img, 0); break;
    case 5: cv::transpose(*img, *img); break;
    case 6: cv::transpose(*img, *img); cv::flip(*img, *img, 1); break;
    case 7: cv::transpose(*img, *img); cv::flip(*img, *img, -1); break;
    case 8: cv::transpose(*img, *img); cv::flip(*img, *img, 0); break;
    default: break;
  }
}

// 1: decoded into `out`; 0: failed with `error` set; -1: a JPEG this path leaves to OpenCV
// (4 components: CMYK / YCCK). No C++ object with a destructor lives across setjmp.
int DecodeJpegInto(const unsigned char* data, std::size_t size, int flags, cv::Mat* out, std::string* error,
                   int* orientation) {
  jpeg_decompress_struct cinfo;
  QuietJpegError jerr;
  cinfo.err = jpeg_std_error(&jerr.pub);
  jerr.pub.error_exit = OnJpegError;
  jerr.pub.emit_message = OnJpegEmit;
  jerr.pub.output_message = OnJpegOutput;
  jerr.message[0] = '\0';
  int result = 0;
  if (setjmp(jerr.jump) == 0) {
    jpeg_create_decompress(&cinfo);
    jpeg_mem_src(&cinfo, data, static_cast<unsigned long>(size));
    jpeg_save_markers(&cinfo, JPEG_APP0 + 1, 0xffff);
    jpeg_read_header(&cinfo, TRUE);
    if (cinfo.num_components == 4) {
      result = -1;
    } else {
      const int type = OutputType(cinfo.num_components > 1 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, 8, false, flags);
      const bool color = CV_MAT_CN(type) > 1;
      cinfo.out_color_space = color ? JCS_EXT_BGR : JCS_GRAYSCALE;
      cinfo.out_color_components = color ? 3 : 1;
      jpeg_calc_output_dimensions(&cinfo);
      const std::string big = SizeProblem(cinfo.output_width, cinfo.output_height);
      if (!big.empty()) {
        std::snprintf(jerr.message, sizeof jerr.message, "%s", big.c_str());
        std::longjmp(jerr.jump, 1);
      }
      *orientation = ExifOrientation(cinfo);
      jpeg_start_decompress(&cinfo);
      out->create(static_cast<int>(cinfo.output_height), static_cast<int>(cinfo.output_width), type);
      for (int y = 0; y < out->rows; ++y) {
        JSAMPROW row = out->ptr(y);
        jpeg_read_scanlines(&cinfo, &row, 1);
      }
      jpeg_finish_decompress(&cinfo);
      result = 1;
    }
  } else {
    *error = jerr.message[0] ? jerr.message : "libjpeg error";
  }
  jpeg_destroy_decompress(&cinfo);
  return result;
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
  const int reduced = cv::IMREAD_REDUCED_GRAYSCALE_2 | cv::IMREAD_REDUCED_GRAYSCALE_4 | cv::IMREAD_REDUCED_GRAYSCALE_8;
  if (size >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF && (flags < 0 || (flags & reduced) == 0)) {
    cv::Mat out;
    std::string error;
    int orientation = 1;
    const int r = DecodeJpegInto(data, size, flags, &out, &error, &orientation);
    if (r == 0) throw std::runtime_error(source + ": cannot decode image (JPEG: " + error + ")");
    if (r == 1) {
      if ((flags & cv::IMREAD_IGNORE_ORIENTATION) == 0 && flags != cv::IMREAD_UNCHANGED) ApplyOrientation(orientation, &out);
      return out;
    }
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
