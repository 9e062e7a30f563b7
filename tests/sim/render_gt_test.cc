// Renderer ground truth (sim/renderer.h): back-projected depth lands on the model
// surface at the GT pose, masks and counts are consistent (BOP scene_gt_info
// semantics), fully hidden objects have visib_fract 0, truncated objects keep their
// whole amodal silhouette, objects behind the camera are handled.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/random.h"
#include "models/model_library.h"
#include "models/primitives.h"
#include "scenes/scene.h"
#include "sim/renderer.h"
#include "tests/sim/test_meshes.h"

namespace testbed {
namespace {

using test_meshes::MakeModel;

// Torus about z: major radius R, tube radius r.
Mesh Torus(float R, float r, int nu, int nv) {
  Mesh m;
  const double kPi = 3.14159265358979323846;
  for (int i = 0; i < nu; ++i) {
    const double u = 2 * kPi * i / nu;
    for (int j = 0; j < nv; ++j) {
      const double v = 2 * kPi * j / nv;
      const Eigen::Vector3f n(static_cast<float>(std::cos(v) * std::cos(u)),
                              static_cast<float>(std::cos(v) * std::sin(u)),
                              static_cast<float>(std::sin(v)));
      m.positions.push_back(Eigen::Vector3f(static_cast<float>(R * std::cos(u)),
                                            static_cast<float>(R * std::sin(u)), 0) + r * n);
      m.normals.push_back(n);
    }
  }
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const int a = i * nv + j, b = ((i + 1) % nu) * nv + j;
      const int a1 = i * nv + (j + 1) % nv, b1 = ((i + 1) % nu) * nv + (j + 1) % nv;
      m.triangles.emplace_back(a, b, b1);
      m.triangles.emplace_back(a, b1, a1);
    }
  }
  m.materials = {Material{}};
  return m;
}

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

double PointToMesh(const Mesh& m, const Eigen::Vector3d& p) {
  double best = 1e30;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.positions[t[0]].cast<double>();
    const Eigen::Vector3d b = m.positions[t[1]].cast<double>();
    const Eigen::Vector3d c = m.positions[t[2]].cast<double>();
    best = std::min(best, (ClosestOnTriangle(p, a, b, c) - p).squaredNorm());
  }
  return std::sqrt(best);
}

Eigen::Isometry3d RandomPose(RandomStream& rng) {
  Eigen::Vector3d axis(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
  if (axis.norm() < 1e-3) axis = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(rng.Uniform(-3.14, 3.14), axis.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(rng.Uniform(-0.25, 0.25), rng.Uniform(-0.2, 0.2),
                                    rng.Uniform(0.03, 0.12));
  return T;
}

ModelLibrary TestLibrary() {
  ModelLibrary lib;
  lib.Add(MakeModel(1, MakeBox({0.08f, 0.05f, 0.12f})));
  lib.Add(MakeModel(2, Torus(0.05f, 0.015f, 24, 12)));
  lib.Add(MakeModel(3, MakeBox({0.2f, 0.15f, 0.001f})));  // thin plate (side faces ~0.5 % of its area off-axis)
  return lib;
}

cv::Mat And(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat out;
  cv::bitwise_and(a, b, out);
  return out;
}

std::array<int, 4> BopBox(const cv::Mat& mask) {
  if (cv::countNonZero(mask) == 0) return {-1, -1, -1, -1};
  const cv::Rect r = cv::boundingRect(mask);
  return {r.x, r.y, r.width - 1, r.height - 1};
}

// Properties every frame's GT must have, whatever the scene.
void CheckGtConsistency(const Frame& f, const char* what) {
  const cv::Mat valid = f.image.depth > 0;
  for (const InstanceGt& g : f.gt.instances) {
    SCOPED_TRACE(std::string(what) + " gt_id " + std::to_string(g.gt_id));
    ASSERT_EQ(g.mask.type(), CV_8U);
    ASSERT_EQ(g.mask_visib.type(), CV_8U);
    EXPECT_EQ(cv::countNonZero(g.mask_visib & ~g.mask), 0) << "visible not inside amodal";
    EXPECT_EQ(g.px_count_visib, cv::countNonZero(g.mask_visib));
    EXPECT_EQ(g.px_count_valid, cv::countNonZero(And(g.mask, valid)));
    EXPECT_GE(g.px_count_all, cv::countNonZero(g.mask));
    EXPECT_LE(g.px_count_visib, g.px_count_valid);
    EXPECT_EQ(g.bbox_visib, BopBox(g.mask_visib));
    // The id image says the same as mask_visib.
    const cv::Mat mine = (f.gt.instance_ids == (g.gt_id + 1)) & valid;
    EXPECT_EQ(cv::countNonZero(mine != g.mask_visib), 0);
    EXPECT_GE(g.visib_fract, 0.0);
    EXPECT_LE(g.visib_fract, 1.0);
    if (g.px_count_all > 0) {
      EXPECT_DOUBLE_EQ(g.visib_fract, static_cast<double>(g.px_count_visib) / g.px_count_all);
    }
    // Amodal box fully inside the image: the canvas adds nothing.
    const auto& b = g.bbox_obj;
    if (b[0] > 0 && b[1] > 0 && b[0] + b[2] < f.gt.instance_ids.cols - 1 &&
        b[1] + b[3] < f.gt.instance_ids.rows - 1) {
      EXPECT_EQ(g.px_count_all, cv::countNonZero(g.mask));
      EXPECT_EQ(b, BopBox(g.mask));
    }
  }
}

TEST(RenderGt, BackProjectionLandsOnModelSurface) {
  const ModelLibrary lib = TestLibrary();
  Renderer r(lib);
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    RandomStream rng(seed);
    Scene s;
    s.support.texture = "checker";
    const int n = rng.UniformInt(3, 6);
    for (int k = 0; k < n; ++k) {
      ObjectInstance inst;
      inst.obj_id = rng.UniformInt(1, 3);
      inst.world_from_obj = RandomPose(rng);
      s.instances.push_back(inst);
    }
    CameraSpec cam;
    const double az = rng.Uniform(0, 6.28), el = rng.Uniform(0.5, 1.2), dist = rng.Uniform(0.6, 0.9);
    cam.world_from_cam = LookAt(dist * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                                       std::cos(el) * std::sin(az), std::sin(el)),
                                {0, 0, 0.05});
    r.SetScene(s);
    RenderOptions o;
    o.object_coords = true;
    const Frame f = r.Render(cam, o);
    CheckGtConsistency(f, ("seed " + std::to_string(seed)).c_str());
    const auto& in = cam.intrinsics;
    int checked = 0, table = 0;
    double worst = 0, worst_table = 0, worst_oc = 0;
    for (int v = 0; v < in.height; v += 2) {
      for (int u = (v / 2) % 2; u < in.width; u += 2) {
        const float z = f.image.depth.at<float>(v, u);
        if (z <= 0) continue;
        const Eigen::Vector3d p_cam(z * (u - in.cx) / in.fx, z * (v - in.cy) / in.fy, z);
        const int id = f.gt.instance_ids.at<std::uint16_t>(v, u);
        if (id == 0) {
          const Eigen::Vector3d p_world = cam.world_from_cam * p_cam;
          worst_table = std::max(worst_table, std::abs(p_world.z()));
          ++table;
          continue;
        }
        if ((u + v) % 6 != 0) continue;  // subsample the brute-force distance
        const InstanceGt& g = f.gt.instances[id - 1];
        const Eigen::Vector3d p_obj = g.cam_from_obj.inverse() * p_cam;
        worst = std::max(worst, PointToMesh(lib.Get(g.obj_id)->mesh, p_obj));
        const cv::Vec3f oc = f.gt.object_coords.at<cv::Vec3f>(v, u);
        worst_oc = std::max(worst_oc, (Eigen::Vector3d(oc[0], oc[1], oc[2]) - p_obj).norm());
        ++checked;
      }
    }
    EXPECT_GT(checked, 200) << "seed " << seed;
    EXPECT_GT(table, 1000) << "seed " << seed;
    EXPECT_LT(worst, 5e-4) << "seed " << seed;
    EXPECT_LT(worst_table, 5e-4) << "seed " << seed;
    EXPECT_LT(worst_oc, 5e-4) << "seed " << seed;
  }
}

TEST(RenderGt, FullyHiddenObjectHasZeroVisibility) {
  const ModelLibrary lib = TestLibrary();
  Renderer r(lib);
  Scene s;
  s.support.enabled = false;
  ObjectInstance small, wall;
  small.obj_id = 2;  // torus, 13 cm across
  small.world_from_obj.translation() = Eigen::Vector3d(0, 0, 1.0);
  wall.obj_id = 3;  // 20 x 15 cm plate, in front
  wall.world_from_obj.translation() = Eigen::Vector3d(0, 0, 0.6);
  s.instances = {small, wall};
  r.SetScene(s);
  CameraSpec cam;  // identity: looking along +z
  const Frame f = r.Render(cam, RenderOptions{});
  CheckGtConsistency(f, "hidden");
  const InstanceGt& g = f.gt.instances[0];
  EXPECT_GT(g.px_count_all, 1000);
  EXPECT_EQ(g.px_count_visib, 0);
  EXPECT_EQ(g.visib_fract, 0.0);
  EXPECT_EQ(g.bbox_visib, (std::array<int, 4>{-1, -1, -1, -1}));
  EXPECT_NE(g.bbox_obj, (std::array<int, 4>{-1, -1, -1, -1}));
  EXPECT_EQ(g.px_count_valid, cv::countNonZero(g.mask));  // the wall gives valid depth
  EXPECT_GT(f.gt.instances[1].visib_fract, 0.99);
  // Move the wall aside: now the torus is fully visible.
  s.instances[1].world_from_obj.translation() = Eigen::Vector3d(0.5, 0, 0.6);
  r.SetScene(s);
  const Frame f2 = r.Render(cam, RenderOptions{});
  EXPECT_EQ(f2.gt.instances[0].px_count_all, g.px_count_all);
  EXPECT_DOUBLE_EQ(f2.gt.instances[0].visib_fract, 1.0);
}

TEST(RenderGt, TruncatedObjectKeepsWholeSilhouette) {
  const ModelLibrary lib = TestLibrary();
  Renderer r(lib);
  Scene s;
  s.support.enabled = false;
  ObjectInstance plate;
  plate.obj_id = 3;  // fronto-parallel at 0.8 m: same projected area anywhere in the plane
  plate.world_from_obj.translation() = Eigen::Vector3d(0, 0, 0.8);
  s.instances = {plate};
  r.SetScene(s);
  CameraSpec cam;
  const Frame inside = r.Render(cam, RenderOptions{});
  const InstanceGt& a = inside.gt.instances[0];
  ASSERT_GT(a.px_count_all, 10000);
  EXPECT_EQ(a.px_count_all, cv::countNonZero(a.mask));
  for (const Eigen::Vector3d& shift : {Eigen::Vector3d(-0.5, 0, 0), Eigen::Vector3d(0.45, 0.3, 0),
                                      Eigen::Vector3d(0, -0.4, 0)}) {
    s.instances[0].world_from_obj.translation() = Eigen::Vector3d(0, 0, 0.8) + shift;
    r.SetScene(s);
    const Frame f = r.Render(cam, RenderOptions{});
    CheckGtConsistency(f, "truncated");
    const InstanceGt& b = f.gt.instances[0];
    EXPECT_NEAR(b.px_count_all, a.px_count_all, 0.02 * a.px_count_all);
    EXPECT_LT(cv::countNonZero(b.mask), 0.8 * b.px_count_all);  // really truncated
    EXPECT_GT(cv::countNonZero(b.mask), 0);
    EXPECT_NEAR(b.bbox_obj[2], a.bbox_obj[2], 2);
    EXPECT_NEAR(b.bbox_obj[3], a.bbox_obj[3], 2);
    EXPECT_LT(b.visib_fract, 0.8);
  }
}

TEST(RenderGt, ObjectsBehindOrAcrossTheCamera) {
  const ModelLibrary lib = TestLibrary();
  Renderer r(lib);
  Scene s;
  s.support.enabled = false;
  ObjectInstance behind, across, front;
  behind.obj_id = 1;
  behind.world_from_obj.translation() = Eigen::Vector3d(0, 0, -0.5);
  across.obj_id = 3;  // plate standing along the optical axis, crossing z = 0 beside the camera
  across.world_from_obj.linear() =
      Eigen::AngleAxisd(1.5707963, Eigen::Vector3d::UnitY()).toRotationMatrix();
  across.world_from_obj.translation() = Eigen::Vector3d(0.05, 0, 0.0);
  front.obj_id = 2;
  front.world_from_obj.translation() = Eigen::Vector3d(0, 0, 0.7);
  s.instances = {behind, across, front};
  r.SetScene(s);
  CameraSpec cam;
  cam.min_depth_m = 0.01;
  const Frame f = r.Render(cam, RenderOptions{});
  CheckGtConsistency(f, "behind");
  EXPECT_EQ(f.gt.instances[0].px_count_all, 0);
  EXPECT_EQ(f.gt.instances[0].bbox_obj, (std::array<int, 4>{-1, -1, -1, -1}));
  EXPECT_GT(f.gt.instances[1].px_count_all, 0);  // the part in front of the camera
  EXPECT_GT(f.gt.instances[2].px_count_visib, 0);
}

}  // namespace
}  // namespace testbed
