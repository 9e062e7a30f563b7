// Pinhole maths (core/camera.h) by properties over random samples: Project undoes
// Unproject, Unproject undoes Project, both agree with K, the float overload rounds as
// documented.
#include <gtest/gtest.h>

#include <cmath>

#include "core/camera.h"
#include "core/random.h"

namespace testbed {
namespace {

// A random but valid camera: 64..2048 px wide, f 100..2000 px, principal point anywhere
// in the image.
CameraIntrinsics RandomCamera(RandomStream& rng) {
  CameraIntrinsics k;
  k.width = rng.UniformInt(64, 2048);
  k.height = rng.UniformInt(64, 2048);
  k.fx = rng.Uniform(100, 2000);
  k.fy = k.fx * rng.Uniform(0.9, 1.1);
  k.cx = rng.Uniform(0, k.width - 1);
  k.cy = rng.Uniform(0, k.height - 1);
  return k;
}

TEST(CameraIntrinsics, ProjectUndoesUnprojectOverRandomPixelsAndDepths) {
  RandomStream rng(11);
  for (int trial = 0; trial < 2000; ++trial) {
    const CameraIntrinsics k = RandomCamera(rng);
    const Eigen::Vector2d px(rng.Uniform(-0.5, k.width - 0.5), rng.Uniform(-0.5, k.height - 0.5));
    const double z = rng.Uniform(0.05, 20.0);
    const Eigen::Vector3d p = k.Unproject(px, z);
    EXPECT_EQ(p.z(), z);
    const Eigen::Vector2d back = k.Project(p);
    EXPECT_NEAR(back.x(), px.x(), 1e-9 * (1 + std::abs(px.x()))) << "trial " << trial;
    EXPECT_NEAR(back.y(), px.y(), 1e-9 * (1 + std::abs(px.y()))) << "trial " << trial;
  }
}

TEST(CameraIntrinsics, UnprojectUndoesProjectOverRandomPoints) {
  RandomStream rng(12);
  for (int trial = 0; trial < 2000; ++trial) {
    const CameraIntrinsics k = RandomCamera(rng);
    const Eigen::Vector3d p(rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(0.05, 10));
    const Eigen::Vector3d back = k.Unproject(k.Project(p), p.z());
    EXPECT_LT((back - p).norm(), 1e-9 * (1 + p.norm())) << "trial " << trial;
  }
}

TEST(CameraIntrinsics, ProjectAgreesWithTheKMatrixAndTheRayWithUnproject) {
  RandomStream rng(13);
  for (int trial = 0; trial < 500; ++trial) {
    const CameraIntrinsics k = RandomCamera(rng);
    const Eigen::Vector3d p(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(0.1, 8));
    const Eigen::Vector3d h = k.K() * p;
    const Eigen::Vector2d px = k.Project(p);
    EXPECT_NEAR(px.x(), h.x() / h.z(), 1e-9 * (1 + std::abs(px.x())));
    EXPECT_NEAR(px.y(), h.y() / h.z(), 1e-9 * (1 + std::abs(px.y())));
    // The ray of a pixel is its point at z = 1, exactly.
    const Eigen::Vector3d ray = k.Ray(px);
    EXPECT_EQ(ray, k.Unproject(px, 1.0));
    EXPECT_EQ(ray.z(), 1.0);
  }
}

TEST(CameraIntrinsics, ProjectFollowsTheOpenCvConvention) {
  CameraIntrinsics k;  // 640 x 480, f 525, centre (319.5, 239.5)
  // The optical axis hits the principal point; +x goes right, +y goes down.
  EXPECT_EQ(k.Project(Eigen::Vector3d(0, 0, 2)), Eigen::Vector2d(319.5, 239.5));
  const Eigen::Vector2d right_down = k.Project(Eigen::Vector3d(0.1, 0.2, 1));
  EXPECT_GT(right_down.x(), 319.5);
  EXPECT_GT(right_down.y(), 239.5);
  EXPECT_DOUBLE_EQ(right_down.x(), 525 * 0.1 + 319.5);
  EXPECT_DOUBLE_EQ(right_down.y(), 525 * 0.2 + 239.5);
}

TEST(CameraIntrinsics, FloatUnprojectRoundsTheRayToFloatBeforeScaling) {
  RandomStream rng(14);
  for (int trial = 0; trial < 1000; ++trial) {
    const CameraIntrinsics k = RandomCamera(rng);
    const Eigen::Vector2d px(rng.UniformInt(0, k.width - 1), rng.UniformInt(0, k.height - 1));
    const float z = static_cast<float>(rng.Uniform(0.05, 10));
    const Eigen::Vector3f pf = k.Unproject(px, z);
    // Bitwise what float clouds from CV_32F depth images compute by hand.
    EXPECT_EQ(pf.x(), static_cast<float>((px.x() - k.cx) / k.fx) * z);
    EXPECT_EQ(pf.y(), static_cast<float>((px.y() - k.cy) / k.fy) * z);
    EXPECT_EQ(pf.z(), z);
    // And close to the double result.
    const Eigen::Vector3d pd = k.Unproject(px, static_cast<double>(z));
    EXPECT_LT((pf.cast<double>() - pd).norm(), 1e-5 * (1 + pd.norm()));
  }
}

TEST(CameraIntrinsics, IsValidNamesTheBrokenField) {
  std::string error;
  CameraIntrinsics k;
  EXPECT_TRUE(k.IsValid(&error));
  k.fy = std::nan("");
  EXPECT_FALSE(k.IsValid(&error));
  EXPECT_EQ(error, "fy: must be finite and > 0, got nan");
  k = CameraIntrinsics{};
  k.width = 0;
  EXPECT_FALSE(k.IsValid(nullptr));  // no error string wanted
}

}  // namespace
}  // namespace testbed
