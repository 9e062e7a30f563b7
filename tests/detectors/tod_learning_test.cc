// TOD learning (detectors/tod/learning.h): the object on the fiducial board, rendered
// by the simulator. Fiducial poses match the simulator's exact poses; the region of
// interest covers the object's exact silhouette; registered depth lies on the exact
// surface; runs are deterministic for any thread count; the dithered-binary fallback
// rescues views plain chessboard detection loses.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "detectors/tod/learning.h"
#include "detectors/tod/learning_board.h"
#include "detectors/tod/learning_fiducials.h"
#include "models/model_library.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

const ModelLibrary& Lib() {
  static const ModelLibrary lib = ModelLibrary::Builtin();
  return lib;
}

double RotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Matrix3d d = a.linear().transpose() * b.linear();
  return std::acos(std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
}

// The object alone at the view's exact pose, seen by the view's colour camera.
struct Exact {
  cv::Mat mask;   // CV_8U 0/255
  cv::Mat depth;  // CV_32F metres
};
Exact RenderExact(const LearnedView& v) {
  Scene scene;
  scene.support.enabled = false;
  ObjectInstance inst;
  inst.obj_id = v.obj_id;
  inst.world_from_obj = v.cam_from_obj_exact;
  scene.instances = {inst};
  CameraSpec cam;
  cam.name = "exact";
  cam.intrinsics = v.intrinsics;  // world = camera frame
  scene.cameras = {cam};
  Renderer r(Lib());
  r.SetScene(scene);
  RenderOptions ro;
  ro.color = false;
  Frame f = r.Render(cam, ro);
  return {f.gt.instances.at(0).mask, f.image.depth};
}

double IoU(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat i, u;
  cv::bitwise_and(a, b, i);
  cv::bitwise_or(a, b, u);
  return static_cast<double>(cv::countNonZero(i)) / std::max(1, cv::countNonZero(u));
}

double Median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size() / 2;
  return v.size() % 2 ? v[n] : 0.5 * (v[n - 1] + v[n]);
}

// Small settings for tests: few views, half-resolution depth.
LearnOptions Small(LearnPoses poses, int views) {
  LearnOptions o;
  o.poses = poses;
  o.views = views;
  o.depth_width = 320;
  o.depth_height = 240;
  o.roi_min_neighbors = 6;  // a quarter of the depth points: a quarter of the neighbours
  return o;
}

TEST(TodLearning, RejectsBadOptionsAndUnknownIds) {
  LearnOptions o;
  o.views = 0;
  EXPECT_THROW(LearnViews(Lib(), 1, o), std::invalid_argument);
  o = LearnOptions{};
  o.elevation_deg = 95;
  EXPECT_THROW(LearnViews(Lib(), 1, o), std::invalid_argument);
  o = LearnOptions{};
  o.distance_m = -1;
  EXPECT_THROW(LearnViews(Lib(), 1, o), std::invalid_argument);
  EXPECT_THROW(LearnViews(Lib(), 987654, LearnOptions{}), std::invalid_argument);
  try {
    o = LearnOptions{};
    o.threads = -2;
    LearnViews(Lib(), 1, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("threads"), std::string::npos) << e.what();
  }
}

TEST(TodLearning, GroundTruthPosesAreExactAndDepthIsRegistered) {
  LearnOptions o = Small(LearnPoses::kGroundTruth, 4);
  LearnStats st;
  const std::vector<LearnedView> views = LearnViews(Lib(), 2, o, &st);
  ASSERT_EQ(views.size(), 4u);
  EXPECT_EQ(st.views_rendered, 4);
  EXPECT_EQ(st.views_posed, 4);
  EXPECT_EQ(st.views_failed, 0);
  EXPECT_EQ(st.median_translation_error_m, 0.0);
  for (const LearnedView& v : views) {
    EXPECT_EQ(v.obj_id, 2);
    EXPECT_TRUE(v.cam_from_obj.isApprox(v.cam_from_obj_exact, 0.0));
    EXPECT_EQ(v.color.type(), CV_8UC3);
    EXPECT_EQ(v.color.cols, o.color_width);
    EXPECT_EQ(v.color.rows, o.color_height);
    EXPECT_EQ(v.depth.type(), CV_32F);
    EXPECT_EQ(v.depth.size(), v.color.size());
    EXPECT_EQ(v.mask.type(), CV_8U);
    EXPECT_EQ(v.mask.size(), v.color.size());
    // Registered depth lies on the exact surface inside the (eroded) exact silhouette.
    const Exact ex = RenderExact(v);
    cv::Mat inner;
    cv::erode(ex.mask, inner, cv::Mat(), cv::Point(-1, -1), 6);
    std::vector<double> err;
    int with_depth = 0, total = 0;
    for (int y = 0; y < inner.rows; ++y) {
      for (int x = 0; x < inner.cols; ++x) {
        if (!inner.at<std::uint8_t>(y, x)) continue;
        ++total;
        const float d = v.depth.at<float>(y, x);
        if (d > 0) {
          ++with_depth;
          err.push_back(std::abs(d - ex.depth.at<float>(y, x)));
        }
      }
    }
    ASSERT_GT(total, 1000);
    EXPECT_GT(with_depth, 0.7 * total) << "view " << v.view_index;
    EXPECT_LT(Median(err), 0.006) << "view " << v.view_index;  // Kinect noise ~2-3 mm at 1 m
  }
}

TEST(TodLearning, FiducialPosesMatchExactPosesAndMaskCoversObject) {
  for (int id : {1, 4}) {
    LearnOptions o = Small(LearnPoses::kFiducials, 8);
    LearnStats st;
    const std::vector<LearnedView> views = LearnViews(Lib(), id, o, &st);
    EXPECT_EQ(st.views_rendered, 8);
    EXPECT_EQ(st.views_posed + st.views_failed, 8);
    EXPECT_GE(st.views_posed, 7) << "object " << id;
    ASSERT_EQ(static_cast<int>(views.size()), st.views_posed);
    EXPECT_LT(st.median_translation_error_m, 0.005) << "object " << id;
    EXPECT_LT(st.median_rotation_error_deg, 1.0) << "object " << id;
    std::vector<double> terr, ious, precision, recall;
    for (const LearnedView& v : views) {
      terr.push_back((v.cam_from_obj.translation() - v.cam_from_obj_exact.translation()).norm());
      const Exact ex = RenderExact(v);
      ious.push_back(IoU(v.mask, ex.mask));
      cv::Mat inter;
      cv::bitwise_and(v.mask, ex.mask, inter);
      precision.push_back(static_cast<double>(cv::countNonZero(inter)) /
                          std::max(1, cv::countNonZero(v.mask)));
      recall.push_back(static_cast<double>(cv::countNonZero(inter)) /
                       std::max(1, cv::countNonZero(ex.mask)));
    }
    EXPECT_NEAR(Median(terr), st.median_translation_error_m, 1e-12);
    // The mask misses what the Kinect does not measure (dark print, grazing faces,
    // projector shadow, the first 8 mm above the board) and little else.
    EXPECT_GT(*std::min_element(ious.begin(), ious.end()), 0.5) << "object " << id;
    EXPECT_GT(Median(ious), 0.75) << "object " << id;
    EXPECT_GT(Median(recall), 0.75) << "object " << id;
    EXPECT_GT(Median(precision), 0.95) << "object " << id;
  }
}

TEST(TodLearning, DeterministicForAnyThreadCount) {
  LearnOptions o = Small(LearnPoses::kFiducials, 3);
  o.color_width = 960;
  o.color_height = 768;
  o.threads = 1;
  const std::vector<LearnedView> a = LearnViews(Lib(), 3, o);
  o.threads = 3;
  const std::vector<LearnedView> b = LearnViews(Lib(), 3, o);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].view_index, b[k].view_index);
    EXPECT_EQ(cv::norm(a[k].color, b[k].color, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a[k].depth, b[k].depth, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a[k].mask, b[k].mask, cv::NORM_INF), 0.0);
    EXPECT_TRUE(a[k].cam_from_obj.isApprox(b[k].cam_from_obj, 0.0));
  }
  // Another seed changes the sensor noise (so the comparison above could fail).
  o.seed = 2;
  const std::vector<LearnedView> c = LearnViews(Lib(), 3, o);
  ASSERT_FALSE(c.empty());
  EXPECT_GT(cv::norm(a[0].depth, c[0].depth, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace testbed

namespace testbed {
namespace {

TEST(TodLearning, DitheredBinaryIsBinaryAndKeepsTheGreyLevel) {
  cv::Mat grey(64, 256, CV_8U);
  for (int y = 0; y < grey.rows; ++y) {
    for (int x = 0; x < grey.cols; ++x) grey.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(x);
  }
  const cv::Mat d = tod_learning::DitheredBinary(grey);
  ASSERT_EQ(d.size(), grey.size());
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      const int v = d.at<std::uint8_t>(y, x);
      ASSERT_TRUE(v == 0 || v == 255) << v;
    }
  }
  // Column bands keep their (stretched) grey level on average.
  for (int x0 = 16; x0 < 240; x0 += 32) {
    const double m = cv::mean(d(cv::Rect(x0, 0, 16, 64)))[0];
    const double expect = std::clamp(255.0 * (x0 + 7.5 - 2) / (253 - 2), 0.0, 255.0);
    EXPECT_NEAR(m, expect, 20.0) << "band at x " << x0;
  }
}

// A dim board in a bright room (light_scale 0.15): OpenCV's detector (with its fast
// pre-check) loses most views on the grey image; the dithered binary fallback, as in
// the thesis, gets some of them back with accurate poses.
TEST(TodLearning, DitheredFallbackRescuesDimViews) {
  LearnOptions o = Small(LearnPoses::kFiducials, 8);
  o.light_scale = 0.15;
  o.color_noise_sigma = 0.01;
  o.dithered_fallback = false;
  LearnStats plain;
  LearnViews(Lib(), 1, o, &plain);
  o.dithered_fallback = true;
  LearnStats with;
  const std::vector<LearnedView> views = LearnViews(Lib(), 1, o, &with);
  EXPECT_EQ(plain.views_fallback, 0);
  EXPECT_GT(plain.views_failed, 0);  // the degradation is real
  EXPECT_GE(with.views_fallback, 1);
  EXPECT_EQ(with.views_posed, plain.views_posed + with.views_fallback);
  int rescued = 0;
  for (const LearnedView& v : views) {
    if (!v.fallback_used) continue;
    ++rescued;
    EXPECT_LT((v.cam_from_obj.translation() - v.cam_from_obj_exact.translation()).norm(), 0.005)
        << "view " << v.view_index;
    EXPECT_LT(RotationErrorDeg(v.cam_from_obj, v.cam_from_obj_exact), 1.0) << "view " << v.view_index;
  }
  EXPECT_EQ(rescued, with.views_fallback);
}

}  // namespace
}  // namespace testbed
