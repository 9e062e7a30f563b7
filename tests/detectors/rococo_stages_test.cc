// Paper 001 IV's stages on generated data: co-occurrence histograms from integral images
// against a brute-force count, the Haar texture descriptor, the distance-histogram word
// of a plane and of a sphere, and the detectors' parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "detectors/detector.h"
#include "detectors/rococo/cooccurrence.h"
#include "detectors/rococo/texture_shape.h"

namespace testbed::rococo {
namespace {

TEST(RococoCooccurrence, IntegralWindowsEqualBruteForceCounts) {
  std::mt19937 rng(5);
  cv::Mat idx(40, 50, CV_8U);
  for (int y = 0; y < idx.rows; ++y)
    for (int x = 0; x < idx.cols; ++x) idx.at<unsigned char>(y, x) = rng() % 5 == 0 ? 255 : rng() % 3;
  const std::vector<int> dist = {1, 2};
  const CooccurrenceIntegral ch(idx, 3, dist);
  ASSERT_EQ(ch.Bins(), 6 * 2);
  const cv::Rect win(7, 5, 20, 17);
  const std::vector<float> h = ch.Window(win);
  // Brute force: pairs starting in the window, 4 directions per distance, unordered.
  std::vector<double> ref(12, 0.0);
  auto bin = [](int a, int b) {
    if (a > b) std::swap(a, b);
    int k = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = i; j < 3; ++j, ++k)
        if (i == a && j == b) return k;
    return -1;
  };
  for (int y = win.y; y < win.y + win.height; ++y)
    for (int x = win.x; x < win.x + win.width; ++x)
      for (int di = 0; di < 2; ++di) {
        const int d = dist[di], g = std::max(1, int(std::lround(d / std::sqrt(2.0))));
        for (cv::Point o : {cv::Point(d, 0), cv::Point(g, g), cv::Point(0, d), cv::Point(-g, g)}) {
          const int x2 = x + o.x, y2 = y + o.y;
          if (x2 < 0 || x2 >= idx.cols || y2 >= idx.rows) continue;
          const int a = idx.at<unsigned char>(y, x), b = idx.at<unsigned char>(y2, x2);
          if (a == 255 || b == 255) continue;
          ref[static_cast<std::size_t>(bin(a, b) * 2 + di)] += 1.0 / (win.area() * 4 * 2);
        }
      }
  double total = 0;
  for (std::size_t k = 0; k < h.size(); ++k) {
    EXPECT_NEAR(h[k], ref[k], 1e-6) << k;
    total += h[k];
  }
  EXPECT_LE(total, 1.0 + 1e-6);
  EXPECT_NEAR(HistogramIntersection(h, h), total, 1e-6);
  EXPECT_NEAR(ch.Intersection(win, h), total, 1e-5);
}

TEST(RococoClusters, FilterPixelsFarFromEveryCluster) {
  cv::Mat bgr(20, 20, CV_8UC3, cv::Scalar(0, 0, 200));  // red
  bgr(cv::Rect(10, 0, 10, 20)).setTo(cv::Scalar(200, 0, 0));  // blue half
  const cv::Mat f = PixelFeatures(bgr);
  cv::Mat mask = cv::Mat::zeros(20, 20, CV_8U);
  mask(cv::Rect(0, 0, 8, 20)).setTo(255);  // learn the red part only
  const ClusterSet c = LearnClusters(MaskedSamples(f, mask, 1), 2, 1);
  const cv::Mat idx = AssignClusters(f, c);
  EXPECT_NE(idx.at<unsigned char>(10, 3), 255);
  EXPECT_EQ(idx.at<unsigned char>(10, 16), 255);
}

TEST(RococoTexture, HaarVarianceSeparatesTexturesAndIgnoresBrightness) {
  cv::Mat noise(64, 64, CV_8U), fine, coarse;
  cv::RNG rng(9);
  rng.fill(noise, cv::RNG::UNIFORM, 60, 160);
  cv::GaussianBlur(noise, fine, cv::Size(0, 0), 0.7);
  cv::GaussianBlur(noise, coarse, cv::Size(0, 0), 4.0);
  cv::normalize(coarse, coarse, 60, 160, cv::NORM_MINMAX);
  const auto tf = HaarTexture(fine), tc = HaarTexture(coarse);
  // Fine texture: most energy in the first level; coarse: in the last.
  EXPECT_GT(tf[0], tf[6]);
  EXPECT_GT(tc[6], tc[0]);
  EXPECT_NEAR(TextureDistance(tf, tf), 0, 1e-9);
  cv::Mat brighter;
  fine.convertTo(brighter, CV_8U, 1.5);
  EXPECT_LT(TextureDistance(tf, HaarTexture(brighter)), 0.3 * TextureDistance(tf, tc));
}

TEST(RococoShapeWords, PlaneAndSphereGiveDifferentDistanceHistograms) {
  CameraIntrinsics k;
  k.width = 160;
  k.height = 120;
  k.fx = k.fy = 290;
  k.cx = 79.5;
  k.cy = 59.5;
  cv::Mat plane(120, 160, CV_32F, cv::Scalar(1.0f)), sphere(120, 160, CV_32F, cv::Scalar(0.0f));
  const double r = 0.03;  // a 3 cm ball 1 m away
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u) {
      const Eigen::Vector3d ray = k.Ray(Eigen::Vector2d(u, v)).normalized();
      const Eigen::Vector3d c(0, 0, 1);
      const double b = ray.dot(c), disc = b * b - (c.squaredNorm() - r * r);
      if (disc >= 0) sphere.at<float>(v, u) = static_cast<float>((b - std::sqrt(disc)) * ray.z());
    }
  const fast3d::DepthScaleFunction ds{1.0 / 290, 0};
  const auto hp = DistanceHistogram(DepthToCloud(plane, k), 80, 60, 0.025, 8, ds);
  const auto hs = DistanceHistogram(DepthToCloud(sphere, k), 80, 60, 0.025, 8, ds);
  ASSERT_EQ(hp.size(), 8u);
  ASSERT_EQ(hs.size(), 8u);
  double l1 = 0, sum = 0;
  for (int i = 0; i < 8; ++i) {
    l1 += std::abs(hp[i] - hs[i]);
    sum += hp[i];
  }
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_GT(l1, 0.1);  // the ball's surface curves away: its points are farther
  EXPECT_TRUE(DistanceHistogram(DepthToCloud(cv::Mat::zeros(120, 160, CV_32F), k), 80, 60, 0.025, 8, ds).empty());
}

TEST(RococoParams, BadValuesNameTheKey) {
  for (const char* name : {"rfch", "rococo", "rococo3d"}) {
    try {
      MakeDetector(name, R"({"clusters": 0})");
      ADD_FAILURE() << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("'clusters'"), std::string::npos) << e.what();
    }
    try {
      MakeDetector(name, R"({"depth_scale_a": 0.0001, "depth_scale_b": -50})");
      ADD_FAILURE() << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("'depth_scale_b'"), std::string::npos) << e.what();
    }
    EXPECT_EQ(MakeDetector(name, "{}")->Name(), name);
  }
}

}  // namespace
}  // namespace testbed::rococo
