// Scene types: intrinsics, validation, LookAt (OpenCV camera) over random eyes.
#include "scenes/scene.h"

#include <gtest/gtest.h>

#include "core/random.h"
#include "test_library.h"

namespace testbed {
namespace {

TEST(CameraIntrinsics, KMatrixProjectsRays) {
  CameraIntrinsics k;
  k.fx = 500;
  k.fy = 510;
  k.cx = 300.5;
  k.cy = 200.25;
  const Eigen::Matrix3d K = k.K();
  // The ray of pixel (u, v) is ((u - cx) / fx, (v - cy) / fy, 1).
  const Eigen::Vector3d ray((17 - k.cx) / k.fx, (33 - k.cy) / k.fy, 1);
  const Eigen::Vector3d uv = K * ray;
  EXPECT_NEAR(uv.x() / uv.z(), 17, 1e-12);
  EXPECT_NEAR(uv.y() / uv.z(), 33, 1e-12);
  EXPECT_EQ(K(2, 2), 1);
  EXPECT_EQ(K(0, 1), 0);
}

TEST(CameraIntrinsics, IsValidNamesTheField) {
  std::string err;
  CameraIntrinsics k;
  EXPECT_TRUE(k.IsValid(&err));
  k.width = -640;
  EXPECT_FALSE(k.IsValid(&err));
  EXPECT_NE(err.find("width"), std::string::npos) << err;
  EXPECT_NE(err.find("-640"), std::string::npos) << err;
  k = CameraIntrinsics{};
  k.fy = 0;
  EXPECT_FALSE(k.IsValid(&err));
  EXPECT_NE(err.find("fy"), std::string::npos) << err;
  k = CameraIntrinsics{};
  k.cx = std::nan("");
  EXPECT_FALSE(k.IsValid(&err));
  EXPECT_NE(err.find("cx"), std::string::npos) << err;
}

TEST(Scene, IsValidChecksIdsNamesRotations) {
  std::string err;
  Scene s;
  s.instances.push_back({3, Eigen::Isometry3d::Identity(), true});
  s.cameras.push_back(CameraSpec{});
  EXPECT_TRUE(s.IsValid(&err)) << err;

  Scene bad_id = s;
  bad_id.instances[0].obj_id = 0;
  EXPECT_FALSE(bad_id.IsValid(&err));
  EXPECT_NE(err.find("obj_id"), std::string::npos) << err;

  Scene dup = s;
  dup.cameras.push_back(CameraSpec{});
  EXPECT_FALSE(dup.IsValid(&err));
  EXPECT_NE(err.find("duplicate"), std::string::npos) << err;

  Scene skew = s;
  skew.instances[0].world_from_obj.linear()(0, 1) = 1e-3;
  EXPECT_FALSE(skew.IsValid(&err));
  EXPECT_NE(err.find("orthonormal"), std::string::npos) << err;

  Scene mirror = s;
  mirror.cameras[0].world_from_cam.linear()(2, 2) = -1;
  EXPECT_FALSE(mirror.IsValid(&err));
  EXPECT_NE(err.find("reflection"), std::string::npos) << err;

  Scene depth = s;
  depth.cameras[0].max_depth_m = depth.cameras[0].min_depth_m;
  EXPECT_FALSE(depth.IsValid(&err));
  EXPECT_NE(err.find("max_depth"), std::string::npos) << err;

  Scene bad_k = s;
  bad_k.cameras[0].intrinsics.height = 0;
  EXPECT_FALSE(bad_k.IsValid(&err));
  EXPECT_NE(err.find("height"), std::string::npos) << err;
}

TEST(Scene, EqualityIsExact) {
  const Scene a = scenes_test::RandomScene(5);
  Scene b = a;
  EXPECT_TRUE(a == b);
  if (!b.cameras.empty()) {
    b.cameras[0].world_from_cam.translation().x() =
        std::nextafter(b.cameras[0].world_from_cam.translation().x(), 1e9);
    EXPECT_FALSE(a == b);
  }
  b = a;
  b.shadows = !b.shadows;
  EXPECT_TRUE(a != b);
}

// Projects a world point with an OpenCV camera.
Eigen::Vector2d Project(const CameraIntrinsics& k, const Eigen::Isometry3d& world_from_cam,
                        const Eigen::Vector3d& p_world) {
  const Eigen::Vector3d p = world_from_cam.inverse() * p_world;
  return Eigen::Vector2d(k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy);
}

TEST(LookAt, PropertiesOverRandomEyes) {
  RandomStream rng(99);
  const CameraIntrinsics k;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d target(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-0.5, 0.5));
    Eigen::Vector3d eye(rng.Uniform(-3, 3), rng.Uniform(-3, 3), rng.Uniform(-3, 3));
    if ((eye - target).norm() < 0.05) continue;
    // Keep away from looking straight along z (up is then undefined; tested below).
    const Eigen::Vector3d dir = (target - eye).normalized();
    if (std::abs(dir.z()) > 0.999) continue;
    const Eigen::Isometry3d T = LookAt(eye, target);
    const Eigen::Matrix3d R = T.linear();
    ASSERT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_NEAR(R.determinant(), 1.0, 1e-12);
    ASSERT_LT((T.translation() - eye).norm(), 1e-15);
    // z (forward) points at the target.
    ASSERT_LT((R.col(2) - dir).norm(), 1e-12);
    // Image y (down) points downward in the world, image x is horizontal.
    ASSERT_LT(R.col(1).z(), 0.0);
    ASSERT_NEAR(R.col(0).z(), 0.0, 1e-12);
    // The target projects to the principal point, in front of the camera.
    const Eigen::Vector3d t_cam = T.inverse() * target;
    ASSERT_GT(t_cam.z(), 0);
    const Eigen::Vector2d uv = Project(k, T, target);
    ASSERT_NEAR(uv.x(), k.cx, 1e-8);
    ASSERT_NEAR(uv.y(), k.cy, 1e-8);
    // A point above the target appears higher in the image (smaller v).
    const Eigen::Vector2d above = Project(k, T, target + Eigen::Vector3d(0, 0, 0.01));
    ASSERT_LT(above.y(), uv.y());
  }
}

TEST(LookAt, HandlesLookingStraightDownAndCustomUp) {
  const Eigen::Vector3d eye(0.1, 0.2, 1.5), target(0.1, 0.2, 0);
  const Eigen::Isometry3d T = LookAt(eye, target);
  const Eigen::Matrix3d R = T.linear();
  EXPECT_TRUE(R.allFinite());
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R.col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);

  // With up = world y looking along -z, image up (-y_cam) is world +y.
  const Eigen::Isometry3d U = LookAt(eye, target, Eigen::Vector3d::UnitY());
  EXPECT_LT((-U.linear().col(1) - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  EXPECT_LT((U.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
}

}  // namespace
}  // namespace testbed
