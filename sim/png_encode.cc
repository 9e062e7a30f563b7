// PNG encoder on libdeflate (see png_encode.h).
#include "sim/png_encode.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include <libdeflate.h>
#include <zlib.h>

namespace testbed {
namespace {

struct CompressorDeleter {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};
using Compressor = std::unique_ptr<libdeflate_compressor, CompressorDeleter>;

// This thread's compressor for `level` (made on first use; one per level and thread).
libdeflate_compressor* ThreadCompressor(int level) {
  thread_local std::array<Compressor, 10> compressors;
  Compressor& c = compressors[static_cast<std::size_t>(level)];
  if (!c) c.reset(libdeflate_alloc_compressor(level));
  if (!c) throw std::runtime_error("EncodePng: libdeflate_alloc_compressor(" + std::to_string(level) + ") failed");
  return c.get();
}

void PutU32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}

// Frames the chunk of `type` whose data is already at out[start + 8, start + 8 + size):
// length, type, CRC. Returns the end of the chunk.
std::size_t CloseChunk(std::vector<std::uint8_t>& out, std::size_t start, const char* type, std::size_t size) {
  PutU32(&out[start], static_cast<std::uint32_t>(size));
  std::memcpy(&out[start + 4], type, 4);
  const std::uint32_t crc = libdeflate_crc32(0, &out[start + 4], size + 4);
  PutU32(&out[start + 8 + size], crc);
  return start + 8 + size + 4;
}

// Row y of `image` in PNG byte order (RGB / RGBA, 16 bit big-endian) into `raw`.
void RawRow(const cv::Mat& image, int y, std::uint8_t* raw) {
  const int w = image.cols;
  switch (image.type()) {
    case CV_8UC1:
      std::memcpy(raw, image.ptr<std::uint8_t>(y), static_cast<std::size_t>(w));
      break;
    case CV_8UC3: {
      const std::uint8_t* s = image.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x, s += 3, raw += 3) {
        raw[0] = s[2];
        raw[1] = s[1];
        raw[2] = s[0];
      }
      break;
    }
    case CV_8UC4: {
      const std::uint8_t* s = image.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x, s += 4, raw += 4) {
        raw[0] = s[2];
        raw[1] = s[1];
        raw[2] = s[0];
        raw[3] = s[3];
      }
      break;
    }
    default: {  // CV_16UC1
      const std::uint16_t* s = image.ptr<std::uint16_t>(y);
      for (int x = 0; x < w; ++x, raw += 2) {
        raw[0] = static_cast<std::uint8_t>(s[x] >> 8);
        raw[1] = static_cast<std::uint8_t>(s[x]);
      }
      break;
    }
  }
}

int PaethPredictor(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

// One filtered row (PNG spec 9.2): `prev` is the previous raw row (zeros for the first).
void FilterRow(PngFilter filter, const std::uint8_t* raw, const std::uint8_t* prev, std::size_t n,
               std::size_t bpp, std::uint8_t* out) {
  out[0] = static_cast<std::uint8_t>(filter);
  ++out;
  switch (filter) {
    case PngFilter::kNone:
      std::memcpy(out, raw, n);
      break;
    case PngFilter::kSub:
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(raw[i] - (i >= bpp ? raw[i - bpp] : 0));
      break;
    case PngFilter::kUp:
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(raw[i] - prev[i]);
      break;
    case PngFilter::kAverage:
      for (std::size_t i = 0; i < n; ++i) {
        const int a = i >= bpp ? raw[i - bpp] : 0;
        out[i] = static_cast<std::uint8_t>(raw[i] - ((a + prev[i]) >> 1));
      }
      break;
    case PngFilter::kPaeth:
      for (std::size_t i = 0; i < n; ++i) {
        const int a = i >= bpp ? raw[i - bpp] : 0, c = i >= bpp ? prev[i - bpp] : 0;
        out[i] = static_cast<std::uint8_t>(raw[i] - PaethPredictor(a, prev[i], c));
      }
      break;
  }
}

// (bytes per pixel, bit depth, PNG colour type) of a supported cv type.
void PixelFormat(int type, std::size_t* bpp, int* bit_depth, int* color_type) {
  switch (type) {
    case CV_8UC1: *bpp = 1; *bit_depth = 8; *color_type = 0; return;
    case CV_8UC3: *bpp = 3; *bit_depth = 8; *color_type = 2; return;
    case CV_8UC4: *bpp = 4; *bit_depth = 8; *color_type = 6; return;
    case CV_16UC1: *bpp = 2; *bit_depth = 16; *color_type = 0; return;
    default:
      throw std::invalid_argument("EncodePng: image type " + std::to_string(type) +
                                  " not supported (CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1)");
  }
}

// A zlib deflate stream with the Z_RLE strategy, kept per thread and level (deflateReset
// between images: no allocation per image).
struct RunLengthStream {
  z_stream z{};
  bool ready = false;
  ~RunLengthStream() {
    if (ready) deflateEnd(&z);
  }
};

// zlib stream of in[0, size) with the Z_RLE strategy into out[0, bound); its size. zlib
// writes the raw deflate data; the zlib header and the Adler-32 trailer (RFC 1950) are
// framed here with libdeflate's Adler-32, several times faster than zlib's.
std::size_t CompressRunLength(const std::uint8_t* in, std::size_t size, int level, std::uint8_t* out,
                              std::size_t bound) {
  thread_local std::array<RunLengthStream, 10> streams;
  RunLengthStream& s = streams[static_cast<std::size_t>(level)];
  if (!s.ready) {
    if (deflateInit2(&s.z, level, Z_DEFLATED, -15, 8, Z_RLE) != Z_OK) {
      throw std::runtime_error("EncodePng: deflateInit2 failed");
    }
    s.ready = true;
  } else if (deflateReset(&s.z) != Z_OK) {
    throw std::runtime_error("EncodePng: deflateReset failed");
  }
  // CMF 0x78: deflate, 32 KB window; FLG 0x01: no dictionary, check bits (0x7801 % 31 == 0).
  out[0] = 0x78;
  out[1] = 0x01;
  s.z.next_in = const_cast<Bytef*>(in);
  s.z.avail_in = static_cast<uInt>(size);
  s.z.next_out = out + 2;
  s.z.avail_out = static_cast<uInt>(bound - 6);
  const int rc = deflate(&s.z, Z_FINISH);
  if (rc != Z_STREAM_END) throw std::runtime_error("EncodePng: zlib deflate failed");
  const std::size_t n = 2 + s.z.total_out;
  PutU32(out + n, libdeflate_adler32(1, in, size));
  return n + 4;
}

// Per-thread buffers of EncodeInto (kept between images: large allocations are mmap'ed
// and page-faulted afresh each time otherwise).
struct Scratch {
  std::vector<std::uint8_t> filtered, raw, prev, out;
};

// The PNG bytes of `image` in scratch.out (the returned size; scratch.out may be larger).
std::size_t EncodeInto(const cv::Mat& image, const PngEncodeOptions& options, Scratch& scratch) {
  if (image.empty()) throw std::invalid_argument("EncodePng: empty image");
  if (options.level < 0 || options.level > 9) {
    throw std::invalid_argument("EncodePng: level = " + std::to_string(options.level) + ": must be in [0, 9]");
  }
  std::size_t bpp = 0;
  int bit_depth = 0, color_type = 0;
  PixelFormat(image.type(), &bpp, &bit_depth, &color_type);
  const std::size_t row_bytes = bpp * static_cast<std::size_t>(image.cols);
  // Filtered rows: one filter-type byte and row_bytes per row.
  std::vector<std::uint8_t>& filtered = scratch.filtered;
  std::vector<std::uint8_t>& raw = scratch.raw;
  std::vector<std::uint8_t>& prev = scratch.prev;
  const std::size_t filtered_size = (row_bytes + 1) * static_cast<std::size_t>(image.rows);
  if (filtered.size() < filtered_size) filtered.resize(filtered_size);
  raw.resize(row_bytes);
  prev.assign(row_bytes, 0);
  const bool plain_copy = options.filter == PngFilter::kNone && image.type() == CV_8UC1;
  for (int y = 0; y < image.rows; ++y) {
    if (plain_copy) {  // masks, labels: the rows as they are, one copy
      std::uint8_t* row = &filtered[(row_bytes + 1) * static_cast<std::size_t>(y)];
      row[0] = static_cast<std::uint8_t>(PngFilter::kNone);
      std::memcpy(row + 1, image.ptr<std::uint8_t>(y), row_bytes);
      continue;
    }
    RawRow(image, y, raw.data());
    FilterRow(options.filter, raw.data(), prev.data(), row_bytes, bpp,
              &filtered[(row_bytes + 1) * static_cast<std::size_t>(y)]);
    raw.swap(prev);
  }
  libdeflate_compressor* compressor = options.run_length ? nullptr : ThreadCompressor(options.level);
  const std::size_t bound = options.run_length ? compressBound(static_cast<uLong>(filtered_size)) + 6
                                               : libdeflate_zlib_compress_bound(compressor, filtered_size);
  static const std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  // Signature, IHDR (8 + 13 + 4), IDAT (8 + data + 4), IEND (12).
  std::vector<std::uint8_t>& out = scratch.out;
  if (out.size() < 8 + 25 + 12 + bound + 12) out.resize(8 + 25 + 12 + bound + 12);
  std::memcpy(out.data(), kSignature, 8);
  // IHDR: width, height, bit depth, colour type, compression 0, filter method 0, no interlace.
  std::uint8_t* ihdr = &out[8 + 8];
  PutU32(ihdr, static_cast<std::uint32_t>(image.cols));
  PutU32(ihdr + 4, static_cast<std::uint32_t>(image.rows));
  ihdr[8] = static_cast<std::uint8_t>(bit_depth);
  ihdr[9] = static_cast<std::uint8_t>(color_type);
  ihdr[10] = ihdr[11] = ihdr[12] = 0;
  std::size_t end = CloseChunk(out, 8, "IHDR", 13);
  std::uint8_t* idat_data = &out[end + 8];
  const std::size_t n =
      options.run_length ? CompressRunLength(filtered.data(), filtered_size, options.level, idat_data, bound)
                         : libdeflate_zlib_compress(compressor, filtered.data(), filtered_size, idat_data, bound);
  if (n == 0) throw std::runtime_error("EncodePng: libdeflate_zlib_compress failed");
  end = CloseChunk(out, end, "IDAT", n);
  return CloseChunk(out, end, "IEND", 0);
}

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

}  // namespace

std::vector<std::uint8_t> EncodePng(const cv::Mat& image, const PngEncodeOptions& options) {
  Scratch& scratch = ThreadScratch();
  const std::size_t n = EncodeInto(image, options, scratch);
  return std::vector<std::uint8_t>(scratch.out.begin(), scratch.out.begin() + static_cast<std::ptrdiff_t>(n));
}

void WritePngFile(const std::filesystem::path& file, const cv::Mat& image, const PngEncodeOptions& options) {
  Scratch& scratch = ThreadScratch();
  const std::size_t n = EncodeInto(image, options, scratch);
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) throw std::runtime_error(file.string() + ": image write failed: cannot open");
  const std::size_t written = std::fwrite(scratch.out.data(), 1, n, f);
  const bool closed = std::fclose(f) == 0;
  if (written != n || !closed) throw std::runtime_error(file.string() + ": image write failed");
}

}  // namespace testbed
