// Paper 001's place-localisation stages on generated data: Horn's absolute orientation,
// the RANSAC around it, the depth-scale calibration, the FAST+3D diagonal check, the
// plane-rectified patch, the Table I pattern's point counts, and the detector's parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "detectors/detector.h"
#include "detectors/fast3d/depth_scale.h"
#include "detectors/fast3d/features.h"
#include "detectors/fast3d/horn.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "sim/depth_cloud.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed::fast3d {
namespace {

Eigen::Isometry3d RandomRigid(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng));
  return T;
}

TEST(Fast3dHorn, RecoversRandomRigidTransformsTo1e9) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Isometry3d truth = RandomRigid(rng);
    std::vector<Eigen::Vector3d> src, dst;
    const int n = 3 + trial % 20;
    for (int i = 0; i < n; ++i) {
      src.emplace_back(u(rng), u(rng), 1.0 + u(rng));
      dst.push_back(truth * src.back());
    }
    Eigen::Isometry3d est;
    ASSERT_TRUE(HornAbsoluteOrientation(src, dst, &est));
    EXPECT_LT((est.linear() - truth.linear()).cwiseAbs().maxCoeff(), 1e-9) << trial;
    EXPECT_LT((est.translation() - truth.translation()).cwiseAbs().maxCoeff(), 1e-9) << trial;
  }
}

TEST(Fast3dHorn, RejectsCollinearPoints) {
  std::vector<Eigen::Vector3d> src = {{0, 0, 1}, {0.1, 0, 1}, {0.2, 0, 1}, {0.5, 0, 1}};
  Eigen::Isometry3d est;
  EXPECT_FALSE(HornAbsoluteOrientation(src, src, &est));
  EXPECT_FALSE(HornAbsoluteOrientation({src[0], src[1]}, {src[0], src[1]}, &est));
}

TEST(Fast3dRansac, FindsTransformAmongHalfOutliers) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Isometry3d truth = RandomRigid(rng);
  std::vector<Eigen::Vector3d> src, dst;
  for (int i = 0; i < 60; ++i) {
    src.emplace_back(u(rng), u(rng), 1.0 + u(rng));
    dst.push_back(i % 2 ? Eigen::Vector3d(u(rng), u(rng), u(rng)) : truth * src.back());
  }
  RigidRansacOptions o;
  o.inlier_m = 0.01;
  const RigidRansacResult r = RansacRigid(src, dst, o);
  ASSERT_TRUE(r.found);
  EXPECT_GE(r.inliers.size(), 30u);
  EXPECT_LE(r.inliers.size(), 33u);  // a few outliers may fall near by chance
  EXPECT_LT((r.dst_from_src.linear() - truth.linear()).norm(), 1e-6);
  // The same seed gives the same answer; too few pairs give none.
  EXPECT_EQ(RansacRigid(src, dst, o).inliers, r.inliers);
  o.min_inliers = 40;
  EXPECT_FALSE(RansacRigid(src, dst, o).found);
}

TEST(Fast3dDepthScale, IdealFitGivesInverseFocalLength) {
  CameraIntrinsics k;
  k.width = 320;
  k.height = 240;
  k.fx = k.fy = 290;
  k.cx = 159.5;
  k.cy = 119.5;
  const DepthScaleFit fit = CalibrateDepthScale(LoadSensorPreset("ideal"), k);
  ASSERT_GE(fit.depth_mm.size(), 6u);
  EXPECT_NEAR(fit.function.a, 1.0 / k.fx, 0.01 / k.fx) << fit.function.a;
  EXPECT_LT(std::abs(fit.function.b), 0.1) << fit.function.b;  // mm / px; pinhole: 0
  // The paper's line gives its reference neighbourhood at its reference depth.
  EXPECT_EQ(DepthScaleFunction{}.NeighbourhoodPx(1700), 25);
  EXPECT_EQ(DepthScaleFunction{}.NeighbourhoodPx(1000), 40);
}

TEST(Fast3dDiagonals, KeepsPlanesAndDropsDepthEdges) {
  cv::Mat depth(100, 100, CV_32F, cv::Scalar(1.0f));
  EXPECT_TRUE(DiagonalsUniform(depth, 50, 50, 25, 0.2, 0.2));
  depth(cv::Rect(50, 0, 50, 100)).setTo(2.0f);  // a 1 m step just right of the centre
  EXPECT_FALSE(DiagonalsUniform(depth, 49, 50, 25, 0.2, 0.2));
  EXPECT_TRUE(DiagonalsUniform(depth, 20, 50, 25, 0.2, 0.2));
  depth.setTo(0.0f);
  EXPECT_FALSE(DiagonalsUniform(depth, 20, 50, 25, 0.2, 0.2));  // no depth
}

// A textured plane through (0, 0, 1) turned by `angle_deg` about the camera's y axis,
// ray cast analytically: grey image and exact depth.
struct PlaneView {
  cv::Mat gray, depth;
};
PlaneView RenderPlane(const cv::Mat& texture, double texture_side_m, double angle_deg, const CameraIntrinsics& k) {
  const double a = angle_deg * M_PI / 180;
  const Eigen::Vector3d p0(0, 0, 1), e1(std::cos(a), 0, std::sin(a)), e2(0, 1, 0);
  const Eigen::Vector3d n = e1.cross(e2);
  PlaneView v{cv::Mat(k.height, k.width, CV_8U), cv::Mat(k.height, k.width, CV_32F)};
  const double px_per_m = texture.cols / texture_side_m;
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const Eigen::Vector3d ray = k.Ray(Eigen::Vector2d(x, y));
      const Eigen::Vector3d X = (n.dot(p0) / n.dot(ray)) * ray;
      const double tu = (X - p0).dot(e1) * px_per_m + 0.5 * texture.cols, tv = (X - p0).dot(e2) * px_per_m + 0.5 * texture.rows;
      cv::Mat px;
      cv::getRectSubPix(texture, cv::Size(1, 1), cv::Point2f(float(tu), float(tv)), px);
      v.gray.at<unsigned char>(y, x) = px.at<unsigned char>(0, 0);
      v.depth.at<float>(y, x) = static_cast<float>(X.z());
    }
  return v;
}

double Ncc(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat r;
  cv::matchTemplate(a, b, r, cv::TM_CCOEFF_NORMED);
  return r.at<float>(0, 0);
}

TEST(Fast3dRectification, PlaneAt45DegMatchesFrontoParallelPatch) {
  cv::Mat noise(256, 256, CV_8U), texture;
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, texture, cv::Size(0, 0), 2.5);
  cv::normalize(texture, texture, 0, 255, cv::NORM_MINMAX);
  CameraIntrinsics k;
  k.width = 200;
  k.height = 200;
  k.fx = k.fy = 580;
  k.cx = k.cy = 99.5;
  const Fast3dOptions o;
  const int omega = o.depth_scale.NeighbourhoodPx(1000, o.omega0_px, o.depth0_mm);
  std::vector<cv::Mat> patches;
  for (double angle : {0.0, 45.0}) {
    const PlaneView v = RenderPlane(texture, 0.4, angle, k);
    const OrganizedCloud cloud = DepthToCloud(v.depth, k);
    PlanarNeighbourhood nb;
    ASSERT_TRUE(FitNeighbourhoodPlane(cloud, k, cv::Point2f(99.5f, 99.5f), omega, o, &nb)) << angle;
    EXPECT_NEAR(std::abs(nb.normal.x()), std::sin(angle * M_PI / 180), 0.01) << angle;
    EXPECT_NEAR(nb.centre.z(), 1.0, 1e-3);
    patches.push_back(RectifiedPatch(v.gray, k, nb, o.patch_px));
    ASSERT_EQ(patches.back().size(), cv::Size(25, 25));
    if (angle > 0) {
      // Without rectification: the same pixel square, resized.
      const int h = omega / 2;
      cv::Mat naive;
      cv::resize(v.gray(cv::Rect(100 - h, 100 - h, 2 * h, 2 * h)), naive, cv::Size(25, 25), 0, 0, cv::INTER_AREA);
      patches.push_back(naive);
    }
  }
  const double rectified = Ncc(patches[0], patches[1]), naive = Ncc(patches[0], patches[2]);
  EXPECT_GT(rectified, 0.9) << "naive " << naive;
  EXPECT_LT(naive, rectified - 0.1);
  // The descriptors of the two rectified patches are near each other.
  const cv::Mat d = SiftPatchDescriptors({patches[0], patches[1], patches[2]});
  ASSERT_EQ(d.rows, 3);
  EXPECT_LT(cv::norm(d.row(0), d.row(1)), cv::norm(d.row(0), d.row(2)));
}

// The patch descriptors are Lowe's histogram as OpenCV computes it: cv::SIFT::compute on
// the same canvas of replicated-border patches (keypoints of size p / 6 at the patch
// centres, octave 0, angle 0) gives the same 128 values up to one unit of rounding.
TEST(Fast3dDescriptors, FastDescriptorsMatchOpenCvSift) {
  std::mt19937 rng(11);
  std::vector<cv::Mat> patches;
  for (int i = 0; i < 40; ++i) {
    cv::Mat noise(25, 25, CV_8U);
    cv::randu(noise, cv::Scalar(0), cv::Scalar(256));
    cv::GaussianBlur(noise, noise, cv::Size(), 1.0 + (rng() % 100) / 50.0);
    cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
    patches.push_back(noise);
  }
  const cv::Mat ours = SiftPatchDescriptors(patches);
  const PatchCanvas canvas = LayOutPatches(patches);
  std::vector<cv::KeyPoint> kps;
  for (const cv::Point& c : canvas.centres) kps.emplace_back(cv::Point2f(c), 25 / 6.0f, 0.0f);
  cv::Mat reference;
  cv::SIFT::create(0, 3, 0.04, 10, 1.6)->compute(canvas.image, kps, reference);
  ASSERT_EQ(reference.rows, ours.rows);
  ASSERT_EQ(ours.cols, 128);
  cv::Mat diff;
  cv::absdiff(ours, reference, diff);
  double max_diff = 0;
  cv::minMaxLoc(diff, nullptr, &max_diff);
  EXPECT_LE(max_diff, 1.0);
  EXPECT_GT(cv::countNonZero(diff == 0), 0.99 * diff.total());
  EXPECT_GT(cv::norm(reference, cv::NORM_L1), 1000.0);  // not all zero
}

// p001_pattern's frontal view at 1 m (ideal sensor): the FAST+3D and SIFT points of
// its poster printed with `texture`.
std::pair<int, int> PatternPoints(const std::string& texture) {
  ScenePreset preset = FindPreset("p001_pattern");
  preset.places.poster_texture = texture;
  preset.places.views_per_place = 1;
  preset.places.angle_deg = Range{0, 0};
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  const Scene scene = GenerateScene(preset, lib, SceneSeed(7, 0));
  Renderer renderer(lib);
  renderer.SetScene(scene);
  const SensorSimulator sim(renderer, SensorPreset{});
  RenderOptions ro;
  ro.ground_truth = false;
  const SensorImage image = sim.Capture(scene.cameras.at(0), ro, 7, 0).frame.image;
  return {ExtractFast3d(image, Fast3dOptions{}).descriptors.rows, ExtractSift(image, 0).descriptors.rows};
}

// Table I's pattern had 846 SIFT and 265 FAST+3D points per frontal image; the flat
// shapes poster gives a fifth of that, the dead-leaves print the paper's order.
TEST(Fast3dPattern, DeadLeavesPrintGivesThePapersPointCounts) {
  const auto [fast_shapes, sift_shapes] = PatternPoints("shapes");
  const auto [fast_leaves, sift_leaves] = PatternPoints("dead_leaves");
  EXPECT_GT(fast_leaves, 50);  // FAST thresholds are absolute: the count follows the light
  EXPECT_LT(fast_leaves, 800);
  EXPECT_GT(sift_leaves, 500);
  EXPECT_LT(sift_leaves, 3000);
  EXPECT_GT(fast_leaves, 2 * fast_shapes);
  EXPECT_GT(sift_leaves, 2 * sift_shapes);
  EXPECT_GT(sift_leaves, 2 * fast_leaves);  // SIFT finds more points (paper: 3.2x)
}

TEST(Fast3dParams, BadValuesNameTheKey) {
  auto message = [](const std::string& json) {
    try {
      MakeDetector("fast3d", json);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(R"({"features": "orb"})").find("'features'"), std::string::npos);
  EXPECT_NE(message(R"({"tau": 2})").find("'tau'"), std::string::npos);
  EXPECT_NE(message(R"({"min_inliers": 2})").find("'min_inliers'"), std::string::npos);
  EXPECT_NE(message(R"({"depth_scale_a": 0.0001, "depth_scale_b": -50})").find("'depth_scale_b'"), std::string::npos);
  EXPECT_NE(message(R"({"train_sensor": "no_such_sensor"})").find("'train_sensor'"), std::string::npos);
  EXPECT_NE(message(R"({"places_poster_texture": "gloss"})").find("'places_poster_texture'"), std::string::npos);
  EXPECT_EQ(message("{}"), "");
}

}  // namespace
}  // namespace testbed::fast3d
