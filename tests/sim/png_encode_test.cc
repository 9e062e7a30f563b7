// PNG encoder (sim/png_encode.h): lossless round trips through the project's reader
// (models/image_decode.h) and OpenCV's, over random images of every supported type,
// filter, strategy and level; strict errors.
#include "sim/png_encode.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "models/image_decode.h"
#include "tests/test_util.h"

namespace testbed {
namespace {

// A random image of `type`: smooth gradients, flat regions and noise, so every filter
// has something to predict and deflate finds both runs and literals.
cv::Mat RandomImage(RandomStream& rng, int type, int w, int h) {
  cv::Mat m(h, w, type);
  const int channels = CV_MAT_CN(type);
  const bool wide = CV_MAT_DEPTH(type) == CV_16U;
  const double noise = rng.Uniform(0, 1) < 0.5 ? 0 : rng.Uniform(1, 40);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < channels; ++c) {
        double v = (x < w / 3) ? 0 : 3.0 * x + 2.0 * y + 50.0 * c;
        v += noise * rng.Uniform(-1, 1);
        if (wide) {
          m.ptr<std::uint16_t>(y)[x] = static_cast<std::uint16_t>(static_cast<long>(v * 97) & 0xFFFF);
        } else {
          m.ptr<std::uint8_t>(y)[x * channels + c] = static_cast<std::uint8_t>(static_cast<long>(v) & 0xFF);
        }
      }
    }
  }
  return m;
}

// A binary 0/255 mask with a few filled discs.
cv::Mat RandomMask(RandomStream& rng, int w, int h) {
  cv::Mat m = cv::Mat::zeros(h, w, CV_8U);
  for (int k = 0; k < 3; ++k) {
    cv::circle(m, {rng.UniformInt(0, w - 1), rng.UniformInt(0, h - 1)}, rng.UniformInt(1, 1 + w / 3),
               cv::Scalar(255), cv::FILLED);
  }
  return m;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(PngEncode, RoundTripsEveryTypeFilterAndLevel) {
  RandomStream rng(11);
  const int types[] = {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1};
  const PngFilter filters[] = {PngFilter::kNone, PngFilter::kSub, PngFilter::kUp, PngFilter::kAverage,
                               PngFilter::kPaeth};
  int cases = 0;
  for (int trial = 0; trial < 6; ++trial) {
    // Sizes include a single pixel, a single row and a single column.
    const int w = trial == 0 ? 1 : (trial == 1 ? 37 : rng.UniformInt(1, 90));
    const int h = trial == 0 ? 1 : (trial == 1 ? 1 : rng.UniformInt(1, 70));
    for (int type : types) {
      const cv::Mat image = RandomImage(rng, type, w, h);
      for (PngFilter filter : filters) {
        for (bool run_length : {false, true}) {
          for (int level : {0, 1, 6, 9}) {
            const std::vector<std::uint8_t> png = EncodePng(image, {level, filter, run_length});
            const cv::Mat ours = DecodeImage(png.data(), png.size(), cv::IMREAD_UNCHANGED, "test");
            ASSERT_TRUE(Same(ours, image)) << "type " << type << " filter " << static_cast<int>(filter)
                                           << " rle " << run_length << " level " << level << " " << w << "x" << h;
            const cv::Mat opencv = cv::imdecode(png, cv::IMREAD_UNCHANGED);
            ASSERT_TRUE(Same(opencv, image));
            ++cases;
          }
        }
      }
      if (image.cols > 2) {  // a view into a wider image: rows are not contiguous
        const cv::Mat roi = image.colRange(1, image.cols - 1);
        for (PngFilter filter : filters) {
          const std::vector<std::uint8_t> png = EncodePng(roi, {1, filter, filter == PngFilter::kNone});
          ASSERT_TRUE(Same(DecodeImage(png.data(), png.size(), cv::IMREAD_UNCHANGED, "roi"), roi));
        }
      }
    }
  }
  EXPECT_EQ(cases, 6 * 4 * 5 * 2 * 4);
}

// The writer's mask path (no filter, run-length) decodes to what cv::imwrite's file
// decodes to, and is smaller.
TEST(PngEncode, MasksDecodeAsImwriteAndAreSmaller) {
  RandomStream rng(5);
  for (int t = 0; t < 5; ++t) {
    const cv::Mat mask = RandomMask(rng, 640, 480);
    std::vector<unsigned char> before;
    ASSERT_TRUE(cv::imencode(".png", mask, before, {cv::IMWRITE_PNG_COMPRESSION, 1}));
    const std::vector<std::uint8_t> after = EncodePng(mask, {1, PngFilter::kNone, true});
    const cv::Mat a = DecodeImage(before.data(), before.size(), cv::IMREAD_UNCHANGED, "before");
    const cv::Mat b = DecodeImage(after.data(), after.size(), cv::IMREAD_UNCHANGED, "after");
    EXPECT_TRUE(Same(a, b));
    EXPECT_LT(after.size(), before.size());
  }
}

TEST(PngEncode, LevelZeroStoresAndHigherLevelsShrink) {
  RandomStream rng(2);
  const cv::Mat image = RandomImage(rng, CV_8UC3, 200, 150);
  const std::size_t stored = EncodePng(image, {0, PngFilter::kSub, false}).size();
  EXPECT_GT(stored, image.total() * 3);  // raw rows plus filter bytes and framing
  const std::size_t fast = EncodePng(image, {1, PngFilter::kSub, false}).size();
  const std::size_t best = EncodePng(image, {9, PngFilter::kSub, false}).size();
  EXPECT_LT(fast, stored);
  EXPECT_LE(best, fast);
}

TEST(PngEncode, BadInputIsAnError) {
  const cv::Mat f32(4, 4, CV_32F, cv::Scalar(0));
  EXPECT_THROW(EncodePng(f32, {}), std::invalid_argument);
  EXPECT_THROW(EncodePng(cv::Mat(), {}), std::invalid_argument);
  const cv::Mat g(4, 4, CV_8U, cv::Scalar(0));
  EXPECT_THROW(EncodePng(g, {10, PngFilter::kNone, false}), std::invalid_argument);
  EXPECT_THROW(EncodePng(g, {-1, PngFilter::kNone, true}), std::invalid_argument);
  try {
    WritePngFile("/nonexistent_dir_png_test/x.png", g, {});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir_png_test/x.png"), std::string::npos);
  }
}

TEST(PngEncode, WritesTheEncodedBytes) {
  RandomStream rng(9);
  const cv::Mat image = RandomImage(rng, CV_16UC1, 64, 48);
  const std::filesystem::path dir = testbed::test::TempDir("png_encode_test", true);
  const std::filesystem::path file = dir / "d.png";
  WritePngFile(file, image, {3, PngFilter::kUp, false});
  EXPECT_TRUE(Same(ReadImageFile(file, cv::IMREAD_ANYDEPTH), image));
  const std::vector<std::uint8_t> bytes = EncodePng(image, {3, PngFilter::kUp, false});
  EXPECT_EQ(testbed::test::ReadFile(file), std::string(bytes.begin(), bytes.end()));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace testbed
