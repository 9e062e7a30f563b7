// The project's image reader: PNG pixels equal cv::imread's for every layout and flag the
// project uses, and broken files are one exception naming the file, with nothing printed
// by libpng (issue 19, item 11).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "models/image_decode.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;

namespace testbed {
namespace {

cv::Mat Pattern(int type) {
  cv::Mat m(37, 53, type);
  cv::randu(m, cv::Scalar::all(0), cv::Scalar::all(CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255));
  return m;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && (a.empty() || cv::norm(a, b, cv::NORM_INF) == 0);
}

TEST(ImageDecode, PngPixelsEqualImread) {
  const fs::path d = test::TempDir("imgdec");
  cv::theRNG().state = 7;
  struct Case {
    std::string name;
    cv::Mat image;
    std::vector<int> params;
  };
  const std::vector<Case> cases = {
      {"gray8", Pattern(CV_8UC1), {}},
      {"gray16", Pattern(CV_16UC1), {}},
      {"bgr8", Pattern(CV_8UC3), {}},
      {"bgra8", Pattern(CV_8UC4), {}},
      {"bgr16", Pattern(CV_16UC3), {}},
      {"bilevel", Pattern(CV_8UC1) > 128, {cv::IMWRITE_PNG_BILEVEL, 1}},
      {"gray8_level9", Pattern(CV_8UC1), {cv::IMWRITE_PNG_COMPRESSION, 9}},
  };
  const int flags[] = {cv::IMREAD_UNCHANGED, cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE, cv::IMREAD_ANYDEPTH,
                       cv::IMREAD_ANYDEPTH | cv::IMREAD_COLOR, cv::IMREAD_ANYCOLOR};
  for (const Case& c : cases) {
    const fs::path f = d / (c.name + ".png");
    ASSERT_TRUE(cv::imwrite(f.string(), c.image, c.params)) << c.name;
    for (int flag : flags) {
      const cv::Mat ours = ReadImageFile(f, flag), theirs = cv::imread(f.string(), flag);
      EXPECT_TRUE(Same(ours, theirs)) << c.name << " flag " << flag << ": type " << ours.type() << " vs "
                                      << theirs.type();
    }
  }
  fs::remove_all(d);
}

// An APP1 EXIF segment (little-endian TIFF, IFD0 with one orientation tag) after SOI.
std::string WithExifOrientation(const std::string& jpeg, int orientation) {
  std::string tiff = std::string("II*\0\x08\0\0\0", 8) + std::string("\x01\0", 2) +
                     std::string("\x12\x01\x03\0\x01\0\0\0", 8) + static_cast<char>(orientation) +
                     std::string("\0\0\0", 3) + std::string(4, '\0');
  const std::string payload = std::string("Exif\0\0", 6) + tiff;
  const std::size_t len = payload.size() + 2;
  return jpeg.substr(0, 2) + "\xFF\xE1" + static_cast<char>(len >> 8) + static_cast<char>(len & 0xFF) + payload +
         jpeg.substr(2);
}

// JPEG goes through libjpeg with OpenCV's parameters (issue 19): pixels equal cv::imread's
// for colour and grey, baseline and progressive, every flag, and EXIF orientations.
TEST(ImageDecode, JpegPixelsEqualImread) {
  const fs::path d = test::TempDir("imgdec_jpeg");
  cv::theRNG().state = 11;
  cv::Mat smooth(41, 67, CV_8UC3);
  for (int y = 0; y < smooth.rows; ++y)
    for (int x = 0; x < smooth.cols; ++x) smooth.at<cv::Vec3b>(y, x) = cv::Vec3b(x * 3, y * 5, (x * y) % 256);
  cv::Mat gray;
  cv::cvtColor(smooth, gray, cv::COLOR_BGR2GRAY);
  const std::vector<std::pair<std::string, std::pair<cv::Mat, std::vector<int>>>> cases = {
      {"noise_q95", {Pattern(CV_8UC3), {cv::IMWRITE_JPEG_QUALITY, 95}}},
      {"smooth_q50", {smooth, {cv::IMWRITE_JPEG_QUALITY, 50}}},
      {"progressive", {smooth, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}}},
      {"gray", {gray, {}}},
  };
  const int flags[] = {cv::IMREAD_UNCHANGED, cv::IMREAD_COLOR, cv::IMREAD_GRAYSCALE, cv::IMREAD_ANYDEPTH,
                       cv::IMREAD_ANYCOLOR, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION};
  for (const auto& [name, c] : cases) {
    std::vector<unsigned char> buf;
    ASSERT_TRUE(cv::imencode(".jpg", c.first, buf, c.second)) << name;
    const std::string bytes(buf.begin(), buf.end());
    for (const int orientation : {1, 3, 6, 8}) {
      const fs::path f = d / (name + "_o" + std::to_string(orientation) + ".jpg");
      std::ofstream(f, std::ios::binary) << (orientation == 1 ? bytes : WithExifOrientation(bytes, orientation));
      for (int flag : flags) {
        const cv::Mat ours = ReadImageFile(f, flag), theirs = cv::imread(f.string(), flag);
        EXPECT_TRUE(Same(ours, theirs)) << f.filename() << " flag " << flag << ": " << ours.size() << " type "
                                        << ours.type() << " vs " << theirs.size() << " type " << theirs.type();
      }
    }
  }
  fs::remove_all(d);
  // The shipped JPEG textures (YCB), what the datasets' textures are made of: three here,
  // all ten with TESTBED_ALL_REAL_MODELS=1.
  std::vector<fs::path> real;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(TESTBED_SOURCE_DIR) / "assets/models/real"))
    if (e.path().extension() == ".jpg") real.push_back(e.path());
  std::sort(real.begin(), real.end());
  ASSERT_GE(real.size(), 10u);
  if (!std::getenv("TESTBED_ALL_REAL_MODELS")) real.resize(3);
  for (const fs::path& f : real) {
    for (int flag : {cv::IMREAD_UNCHANGED, cv::IMREAD_COLOR})
      EXPECT_TRUE(Same(ReadImageFile(f, flag), cv::imread(f.string(), flag))) << f << " flag " << flag;
  }
}

TEST(ImageDecode, BrokenFilesAreOneQuietError) {
  const fs::path d = test::TempDir("imgbad");
  const fs::path good = d / "good.png";
  ASSERT_TRUE(cv::imwrite(good.string(), Pattern(CV_8UC3)));
  const std::string bytes = test::ReadFile(good);
  std::string corrupt = bytes;
  for (std::size_t i = 60; i < corrupt.size() - 20; i += 7) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5A);
  std::vector<unsigned char> jbuf;
  ASSERT_TRUE(cv::imencode(".jpg", Pattern(CV_8UC3), jbuf));
  const std::string jpeg(jbuf.begin(), jbuf.end());
  std::string jcorrupt = jpeg;
  for (std::size_t i = jpeg.size() / 2; i < jpeg.size() - 4; i += 11) jcorrupt[i] = static_cast<char>(0xFF);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"truncated.png", bytes.substr(0, bytes.size() / 2)},
      {"header_only.png", bytes.substr(0, 40)},
      {"corrupt.png", corrupt},
      {"empty.png", ""},
      {"text.png", "not an image at all"},
      // libjpeg printed "Premature end of JPEG file" / "Corrupt JPEG data" (issue 19).
      {"truncated.jpg", jpeg.substr(0, jpeg.size() / 2)},
      {"corrupt.jpg", jcorrupt},
      {"header_only.jpg", jpeg.substr(0, 200)},
      {"soi_only.jpg", jpeg.substr(0, 3)},
      {"huge.png", bytes.substr(0, 16) + std::string("\0\x01\x86\xA0\0\x01\x86\xA0", 8) + bytes.substr(24)},
  };
  for (const auto& [name, content] : bad) {
    const fs::path f = d / name;
    std::ofstream(f, std::ios::binary) << content;
    testing::internal::CaptureStderr();
    std::string message;
    try {
      ReadImageFile(f, cv::IMREAD_COLOR);
    } catch (const std::runtime_error& e) {
      message = e.what();
    }
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_EQ(message.rfind(f.string() + ": cannot ", 0), 0u) << name << ": " << message;
    EXPECT_EQ(err, "") << name << ": libpng / libjpeg printed";
  }
  EXPECT_THROW(ReadImageFile(d / "missing.png", cv::IMREAD_COLOR), std::runtime_error);
  fs::remove_all(d);
}

}  // namespace
}  // namespace testbed
