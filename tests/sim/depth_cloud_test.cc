// Depth to point cloud (sim/depth_cloud.h): reprojection of rendered depth lands on the
// ground-truth surface (the table top at world z = 0), normals agree with the renderer's
// exact normals, the organised layout and invalid pixels, float bits as Unproject's.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "core/random.h"
#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/depth_cloud.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

// One model on the table, seen from a random eye above it.
Scene RandomTableScene(RandomStream& rng, int obj_id) {
  Scene s;
  ObjectInstance inst;
  inst.obj_id = obj_id;
  inst.world_from_obj.translation() = Eigen::Vector3d(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1), 0);
  s.instances = {inst};
  s.support.size_x = 3;
  s.support.size_y = 3;
  CameraSpec cam;
  const double azimuth = rng.Uniform(0, 2 * M_PI), elevation = rng.Uniform(0.6, 1.3), dist = rng.Uniform(0.5, 1.2);
  const Eigen::Vector3d eye(dist * std::cos(elevation) * std::cos(azimuth),
                            dist * std::cos(elevation) * std::sin(azimuth), dist * std::sin(elevation));
  cam.world_from_cam = LookAt(eye, Eigen::Vector3d(0, 0, 0.03));
  s.cameras = {cam};
  return s;
}

TEST(DepthToCloud, RenderedDepthLandsOnTheTableAndNormalsMatchTheRenderer) {
  const ModelLibrary lib = ModelLibrary::Default();
  const int obj_id = lib.Ids().front();
  RandomStream rng(5);
  for (int trial = 0; trial < 3; ++trial) {
    const Scene scene = RandomTableScene(rng, obj_id);
    Renderer r(lib);
    r.SetScene(scene);
    RenderOptions ro;
    ro.color = false;
    ro.normals = true;
    ro.threads = 2;
    const Frame f = r.Render(scene.cameras[0], ro);
    DepthCloudOptions world;
    world.frame = DepthCloudOptions::Frame::kWorld;
    const OrganizedCloud cw = DepthToCloud(f.image, world);
    const OrganizedCloud cc = DepthToCloud(f.image);  // camera frame
    ASSERT_EQ(cw.width, f.image.depth.cols);
    ASSERT_EQ(cw.height, f.image.depth.rows);
    int table = 0, object = 0, normals_close = 0, normals_checked = 0;
    int off_valid = 0, off_pixel = 0, off_depth = 0, off_table = 0, off_world_normal = 0;  // failures
    for (int v = 1; v + 1 < cw.height; ++v) {
      for (int u = 1; u + 1 < cw.width; ++u) {
        const float z = f.image.depth.at<float>(v, u);
        if (cw.Valid(u, v) != (z > 0)) ++off_valid;
        if (!(z > 0)) continue;
        // The camera-frame point reprojects onto its pixel at its depth.
        const Eigen::Vector2d px = f.image.intrinsics.Project(cc.Point(u, v).cast<double>());
        if (std::abs(px.x() - u) > 1e-3 || std::abs(px.y() - v) > 1e-3) ++off_pixel;
        if (cc.Point(u, v).z() != z) ++off_depth;
        const int id = f.gt.instance_ids.at<std::uint16_t>(v, u);
        if (id == 0) {
          // The support plane: world z = 0 (float points a metre away: ~1e-6 m).
          ++table;
          if (std::abs(cw.Point(u, v).z()) > 2e-5f) ++off_table;
        } else {
          ++object;
        }
        // Interior pixels (the same surface all around): the normal agrees with the
        // renderer's exact one (camera frame), and in world frame is that rotated.
        bool interior = true;
        for (int dv = -1; dv <= 1; ++dv)
          for (int du = -1; du <= 1; ++du)
            interior &= f.gt.instance_ids.at<std::uint16_t>(v + dv, u + du) == id &&
                        f.image.depth.at<float>(v + dv, u + du) > 0;
        if (!interior) continue;
        const cv::Vec3f g = f.gt.normals.at<cv::Vec3f>(v, u);
        const Eigen::Vector3f gt(g[0], g[1], g[2]);
        ++normals_checked;
        if (cc.Normal(u, v).dot(gt) > std::cos(10.0 * M_PI / 180)) ++normals_close;
        const Eigen::Vector3f nw = (f.image.world_from_cam.linear().cast<float>() * cc.Normal(u, v));
        if (!std::isnan(nw.x()) && !((nw - cw.Normal(u, v)).norm() < 1e-4f)) ++off_world_normal;
      }
    }
    EXPECT_EQ(off_valid, 0) << "valid points where depth is not > 0 or the reverse";
    EXPECT_EQ(off_pixel, 0) << "points that do not reproject onto their pixel";
    EXPECT_EQ(off_depth, 0) << "camera-frame z other than the depth";
    EXPECT_EQ(off_table, 0) << "table points off world z = 0";
    EXPECT_EQ(off_world_normal, 0) << "world normals that are not the camera normals rotated";
    EXPECT_GT(table, 1000) << "trial " << trial;
    EXPECT_GT(object, 100) << "trial " << trial;
    EXPECT_GT(normals_close, 0.95 * normals_checked) << normals_close << " of " << normals_checked;
  }
}

TEST(DepthToCloud, InvalidPixelsAreNaNAndTheLayoutIsRowMajor) {
  CameraIntrinsics k;
  k.width = 4;
  k.height = 3;
  cv::Mat depth(3, 4, CV_32F, cv::Scalar(1.0f));
  depth.at<float>(1, 2) = 0;
  depth.at<float>(2, 0) = -1;
  depth.at<float>(0, 3) = std::numeric_limits<float>::quiet_NaN();
  const OrganizedCloud c = DepthToCloud(depth, k);
  ASSERT_EQ(c.points.size(), 12u);
  ASSERT_EQ(c.normals.size(), 12u);
  EXPECT_FALSE(c.Valid(2, 1));
  EXPECT_FALSE(c.Valid(0, 2));
  EXPECT_FALSE(c.Valid(3, 0));
  EXPECT_TRUE(std::isnan(c.Normal(2, 1).x()));
  EXPECT_TRUE(c.Valid(1, 1));
  EXPECT_EQ(c.Index(1, 2), 9u);
  // Bitwise the float Unproject of each pixel.
  EXPECT_EQ(c.Point(1, 1), k.Unproject(Eigen::Vector2d(1, 1), 1.0f));
  // A plane facing the camera: normals point back at it.
  EXPECT_LT(c.Normal(1, 0).z(), -0.99f);
  DepthCloudOptions no_normals;
  no_normals.normals = false;
  EXPECT_TRUE(DepthToCloud(depth, k, Eigen::Isometry3d::Identity(), no_normals).normals.empty());
  EXPECT_THROW(DepthToCloud(cv::Mat(3, 4, CV_64F, cv::Scalar(1.0)), k), std::invalid_argument);
}

TEST(DepthToCloud, TargetFrameMovesPointsAsTheFloatTransform) {
  CameraIntrinsics k;
  RandomStream rng(3);
  cv::Mat depth(k.height, k.width, CV_32F);
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) depth.at<float>(v, u) = static_cast<float>(rng.Uniform(0.5, 3));
  Eigen::Isometry3d t_from_cam = Eigen::Isometry3d::Identity();
  t_from_cam.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  t_from_cam.translation() = Eigen::Vector3d(0.1, -0.2, 1.5);
  DepthCloudOptions o;
  o.normals = false;
  const OrganizedCloud c = DepthToCloud(depth, k, t_from_cam, o);
  const Eigen::Matrix3f R = t_from_cam.linear().cast<float>();
  const Eigen::Vector3f t = t_from_cam.translation().cast<float>();
  for (int trial = 0; trial < 200; ++trial) {
    const int u = rng.UniformInt(0, k.width - 1), v = rng.UniformInt(0, k.height - 1);
    const Eigen::Vector3f p = k.Unproject(Eigen::Vector2d(u, v), depth.at<float>(v, u));
    const Eigen::Vector3f expect = R * p + t;
    EXPECT_EQ(c.Point(u, v), expect);
  }
}

}  // namespace
}  // namespace testbed
