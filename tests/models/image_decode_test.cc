// The project's image reader: PNG pixels equal cv::imread's for every layout and flag the
// project uses, and broken files are one exception naming the file, with nothing printed
// by libpng (issue 19, item 11).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "models/image_decode.h"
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
  // JPEG goes through OpenCV.
  ASSERT_TRUE(cv::imwrite((d / "x.jpg").string(), Pattern(CV_8UC3)));
  EXPECT_TRUE(Same(ReadImageFile(d / "x.jpg", cv::IMREAD_COLOR), cv::imread((d / "x.jpg").string())));
  fs::remove_all(d);
}

TEST(ImageDecode, BrokenFilesAreOneQuietError) {
  const fs::path d = test::TempDir("imgbad");
  const fs::path good = d / "good.png";
  ASSERT_TRUE(cv::imwrite(good.string(), Pattern(CV_8UC3)));
  const std::string bytes = test::ReadFile(good);
  std::string corrupt = bytes;
  for (std::size_t i = 60; i < corrupt.size() - 20; i += 7) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5A);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"truncated.png", bytes.substr(0, bytes.size() / 2)},
      {"header_only.png", bytes.substr(0, 40)},
      {"corrupt.png", corrupt},
      {"empty.png", ""},
      {"text.png", "not an image at all"},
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
    EXPECT_EQ(err, "") << name << ": libpng printed";
  }
  EXPECT_THROW(ReadImageFile(d / "missing.png", cv::IMREAD_COLOR), std::runtime_error);
  fs::remove_all(d);
}

}  // namespace
}  // namespace testbed
