// GlRasterizer: analytic depth of planes and boxes (projection and pixel-centre
// convention), and the cross-check against the Embree ray caster over random scenes.
#include "sim/gl_rasterizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "core/random.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

// ---------------------------------------------------------------- test meshes

// Axis-aligned box centred at the origin, flat faces (vertices split per face), UVs per face.
Mesh Box(const Eigen::Vector3f& size, const Eigen::Vector3f& color) {
  Mesh m;
  const Eigen::Vector3f h = size / 2;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = static_cast<float>(sign);
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      // (u, v) axes with u x v = n, so the quad is counter-clockwise seen from outside.
      Eigen::Vector3f u = Eigen::Vector3f::Zero(), v = Eigen::Vector3f::Zero();
      u[a1] = 1;
      v[a2] = 1;
      if (u.cross(v).dot(n) < 0) std::swap(u, v);
      const int base = static_cast<int>(m.positions.size());
      const float cs[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (const auto& c : cs) {
        Eigen::Vector3f p = n.cwiseProduct(h);
        p += c[0] * u.cwiseProduct(h) + c[1] * v.cwiseProduct(h);
        m.positions.push_back(p);
        m.normals.push_back(n);
        m.uvs.emplace_back(0.5f * (c[0] + 1), 0.5f * (c[1] + 1));
      }
      m.triangles.emplace_back(base, base + 1, base + 2);
      m.triangles.emplace_back(base, base + 2, base + 3);
    }
  }
  Material mat;
  mat.base_color = color;
  m.materials.push_back(mat);
  return m;
}

Mesh Sphere(float r, int rings, int segments, const Eigen::Vector3f& color) {
  Mesh m;
  for (int i = 0; i <= rings; ++i) {
    const float th = static_cast<float>(M_PI) * i / rings;
    for (int j = 0; j <= segments; ++j) {
      const float ph = 2.0f * static_cast<float>(M_PI) * j / segments;
      const Eigen::Vector3f n(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph),
                              std::cos(th));
      m.positions.push_back(r * n);
      m.normals.push_back(n);
      m.uvs.emplace_back(static_cast<float>(j) / segments, 1.0f - static_cast<float>(i) / rings);
    }
  }
  const int row = segments + 1;
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = i * row + j, b = a + row;
      if (i > 0) m.triangles.emplace_back(a, b, a + 1);
      if (i < rings - 1) m.triangles.emplace_back(a + 1, b, b + 1);
    }
  }
  Material mat;
  mat.base_color = color;
  m.materials.push_back(mat);
  return m;
}

std::shared_ptr<Texture> Checker(int size, int cells) {
  auto t = std::make_shared<Texture>();
  t->width = t->height = size;
  t->rgb.resize(static_cast<std::size_t>(size) * size * 3);
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const bool on = ((x * cells / size) + (y * cells / size)) % 2 == 0;
      std::uint8_t* p = &t->rgb[(static_cast<std::size_t>(y) * size + x) * 3];
      p[0] = on ? 230 : 40;
      p[1] = on ? 200 : 90;
      p[2] = on ? 60 : 160;
    }
  }
  return t;
}

void AddModel(ModelLibrary& lib, int id, const std::string& name, Mesh mesh) {
  Model m;
  m.id = id;
  m.name = name;
  m.category = "test";
  m.source = "test";
  m.mesh = std::move(mesh);
  lib.Add(std::move(m));
}

// Library: 1 cube 10 cm, 2 flat box, 3 sphere, 4 textured box.
ModelLibrary TestLibrary() {
  ModelLibrary lib;
  AddModel(lib, 1, "cube", Box({0.1f, 0.1f, 0.1f}, {0.8f, 0.2f, 0.2f}));
  AddModel(lib, 2, "slab", Box({0.2f, 0.12f, 0.03f}, {0.2f, 0.7f, 0.3f}));
  AddModel(lib, 3, "ball", Sphere(0.05f, 24, 48, {0.3f, 0.4f, 0.9f}));
  Mesh tb = Box({0.08f, 0.15f, 0.12f}, {1.0f, 1.0f, 1.0f});
  tb.materials[0].texture = Checker(64, 8);
  AddModel(lib, 4, "textured_box", std::move(tb));
  return lib;
}

CameraSpec Camera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  CameraSpec cam;
  cam.intrinsics.width = 640;
  cam.intrinsics.height = 480;
  cam.intrinsics.fx = 570.3;
  cam.intrinsics.fy = 571.1;
  cam.intrinsics.cx = 319.2;
  cam.intrinsics.cy = 241.7;
  cam.world_from_cam = LookAt(eye, target);
  return cam;
}

// ---------------------------------------------------------------- analytic tests

TEST(GlRasterizer, PlaneDepthMatchesAnalyticRayIntersection) {
  ModelLibrary lib;
  GlRasterizer gl(lib);
  RandomStream rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    Scene scene;
    scene.support.size_x = 50;  // fills the view
    scene.support.size_y = 50;
    scene.support.texture = "plain";
    const double az = rng.Uniform(0, 2 * M_PI), el = rng.Uniform(0.4, 1.4);
    const double dist = rng.Uniform(0.5, 2.0);
    const Eigen::Vector3d eye(dist * std::cos(el) * std::cos(az),
                              dist * std::cos(el) * std::sin(az), dist * std::sin(el));
    const CameraSpec cam = Camera(eye, Eigen::Vector3d(rng.Uniform(-0.1, 0.1), 0, 0));
    const GlFrame f = gl.Render(scene, cam);
    ASSERT_EQ(f.depth.type(), CV_32F);
    ASSERT_EQ(f.instance_ids.type(), CV_16U);
    ASSERT_EQ(f.color.type(), CV_8UC3);
    // Plane z = 0 in the camera frame: n_c . X = d.
    const Eigen::Isometry3d cam_from_world = cam.world_from_cam.inverse();
    const Eigen::Vector3d n_c = cam_from_world.linear() * Eigen::Vector3d::UnitZ();
    const double d = n_c.dot(cam_from_world.translation());  // n_c . X = d for X on plane
    const CameraIntrinsics& in = cam.intrinsics;
    int checked = 0;
    double max_err = 0;
    for (int v = 0; v < in.height; v += 3) {
      for (int u = 0; u < in.width; u += 3) {
        const Eigen::Vector3d ray((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0);
        const double denom = n_c.dot(ray);
        const double z = denom != 0 ? d / denom : -1;
        if (!(z > cam.min_depth_m && z < cam.max_depth_m)) continue;
        if (z > 8.0) continue;  // near the horizon: the plane edge
        const float got = f.depth.at<float>(v, u);
        ASSERT_GT(got, 0) << "pixel " << u << "," << v << " expected z " << z;
        max_err = std::max(max_err, std::abs(got - z));
        EXPECT_EQ(f.instance_ids.at<std::uint16_t>(v, u), 0);
        ++checked;
      }
    }
    EXPECT_GT(checked, 1000);
    EXPECT_LT(max_err, 2e-5 + 0.0) << "trial " << trial;
  }
}

TEST(GlRasterizer, BoxSilhouetteFollowsPixelCentreConvention) {
  ModelLibrary lib = TestLibrary();
  GlRasterizer gl(lib);
  RandomStream rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    // A cube face-on in front of a camera at the origin looking along +z (world = camera).
    Scene scene;
    scene.support.enabled = false;
    const double z = rng.Uniform(0.4, 1.5);
    ObjectInstance inst;
    inst.obj_id = 1;
    inst.world_from_obj.translation() =
        Eigen::Vector3d(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.08, 0.08), z + 0.05);
    scene.instances.push_back(inst);
    CameraSpec cam;
    cam.intrinsics = Camera({1, 0, 1}, {0, 0, 0}).intrinsics;
    const GlFrame f = gl.Render(scene, cam);
    const CameraIntrinsics& in = cam.intrinsics;
    const Eigen::Vector3d c = inst.world_from_obj.translation();
    // Front face z = c.z - 0.05, x in [c.x - 0.05, c.x + 0.05], y likewise.
    const double u0 = in.cx + in.fx * (c.x() - 0.05) / z, u1 = in.cx + in.fx * (c.x() + 0.05) / z;
    const double v0 = in.cy + in.fy * (c.y() - 0.05) / z, v1 = in.cy + in.fy * (c.y() + 0.05) / z;
    // The back face (z + 0.1) projects smaller; side faces fill the gap between the two
    // rectangles when the cube is off-axis: pixels there are not checked.
    const double zb = z + 0.1;
    const double bu0 = in.cx + in.fx * (c.x() - 0.05) / zb, bu1 = in.cx + in.fx * (c.x() + 0.05) / zb;
    const double bv0 = in.cy + in.fy * (c.y() - 0.05) / zb, bv1 = in.cy + in.fy * (c.y() + 0.05) / zb;
    const double hu0 = std::min(u0, bu0), hu1 = std::max(u1, bu1);
    const double hv0 = std::min(v0, bv0), hv1 = std::max(v1, bv1);
    int mismatches = 0, inside = 0;
    double max_err = 0;
    for (int v = 0; v < in.height; ++v) {
      for (int u = 0; u < in.width; ++u) {
        const bool in_face = u > u0 && u < u1 && v > v0 && v < v1;
        // Skip pixels whose centre is within 1e-3 px of an edge (rasterisation ties).
        const bool near_edge = std::abs(u - u0) < 1e-3 || std::abs(u - u1) < 1e-3 ||
                               std::abs(v - v0) < 1e-3 || std::abs(v - v1) < 1e-3;
        if (near_edge) continue;
        const bool in_hull = u >= hu0 && u <= hu1 && v >= hv0 && v <= hv1;
        if (!in_face && in_hull) continue;
        const std::uint16_t id = f.instance_ids.at<std::uint16_t>(v, u);
        if ((id == 1) != in_face) ++mismatches;
        if (in_face) {
          ++inside;
          max_err = std::max(max_err, std::abs(f.depth.at<float>(v, u) - z));
        } else {
          EXPECT_EQ(f.depth.at<float>(v, u), 0.0f);
        }
      }
    }
    EXPECT_GT(inside, 1000);
    EXPECT_EQ(mismatches, 0) << "trial " << trial << " u [" << u0 << ", " << u1 << "] v ["
                             << v0 << ", " << v1 << "]";
    EXPECT_LT(max_err, 1e-5);
  }
}

TEST(GlRasterizer, DepthRangeAndBackground) {
  ModelLibrary lib = TestLibrary();
  GlRasterizer gl(lib);
  Scene scene;
  scene.support.enabled = false;
  scene.background = {1.0f, 0.0f, 0.5f};
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, 1.0);
  scene.instances.push_back(inst);
  CameraSpec cam;
  cam.intrinsics.width = 64;
  cam.intrinsics.height = 48;
  cam.intrinsics.fx = cam.intrinsics.fy = 60;
  cam.intrinsics.cx = 31.5;
  cam.intrinsics.cy = 23.5;
  GlFrame f = gl.Render(scene, cam);
  EXPECT_NEAR(f.depth.at<float>(24, 32), 0.95, 1e-6);
  EXPECT_EQ(f.instance_ids.at<std::uint16_t>(24, 32), 1);
  const cv::Vec3b bg = f.color.at<cv::Vec3b>(0, 0);  // BGR
  EXPECT_EQ(bg, cv::Vec3b(128, 0, 255));
  EXPECT_EQ(f.depth.at<float>(0, 0), 0.0f);
  // Beyond max_depth: still occludes (id kept) but depth invalid, like the ray caster.
  cam.max_depth_m = 0.9;
  f = gl.Render(scene, cam);
  EXPECT_EQ(f.depth.at<float>(24, 32), 0.0f);
  EXPECT_EQ(f.instance_ids.at<std::uint16_t>(24, 32), 1);
  // Unknown model id throws.
  scene.instances[0].obj_id = 99;
  EXPECT_THROW(gl.Render(scene, cam), std::out_of_range);
}

TEST(GlRasterizer, InstancesRenderFromSeveralThreads) {
  ModelLibrary lib = TestLibrary();
  Scene scene;
  ObjectInstance inst;
  inst.obj_id = 3;
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, 0.05);
  scene.instances.push_back(inst);
  const CameraSpec cam = Camera({0.5, 0.3, 0.6}, {0, 0, 0.05});
  GlRasterizer shared(lib);
  const GlFrame ref = shared.Render(scene, cam);
  std::vector<cv::Mat> depths(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      if (t % 2 == 0) {
        depths[t] = shared.Render(scene, cam).depth;  // one instance, serialised
      } else {
        GlRasterizer own(lib);  // own context
        depths[t] = own.Render(scene, cam).depth;
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) {
    ASSERT_FALSE(depths[t].empty());
    EXPECT_EQ(cv::norm(depths[t], ref.depth, cv::NORM_INF), 0.0) << "thread " << t;
  }
}

// ---------------------------------------------------------------- vs the ray caster

Scene RandomScene(std::uint64_t seed) {
  RandomStream rng(seed);
  Scene scene;
  scene.name = "random_" + std::to_string(seed);
  scene.support.texture = "plain";
  const int n = rng.UniformInt(3, 7);
  for (int k = 0; k < n; ++k) {
    ObjectInstance inst;
    inst.obj_id = rng.UniformInt(1, 4);
    const Eigen::Vector3d axis =
        Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    inst.world_from_obj.linear() =
        Eigen::AngleAxisd(rng.Uniform(0, 2 * M_PI), axis).toRotationMatrix();
    inst.world_from_obj.translation() =
        Eigen::Vector3d(rng.Uniform(-0.25, 0.25), rng.Uniform(-0.2, 0.2), rng.Uniform(0.06, 0.2));
    scene.instances.push_back(inst);
  }
  Light point;
  point.type = Light::Type::kPoint;
  point.position = Eigen::Vector3d(0.3, -0.4, 1.2);
  point.intensity = 0.4;
  scene.lights.push_back(point);
  const double az = rng.Uniform(0, 2 * M_PI), el = rng.Uniform(0.5, 1.3);
  const double dist = rng.Uniform(0.6, 1.2);
  scene.cameras.push_back(Camera(Eigen::Vector3d(dist * std::cos(el) * std::cos(az),
                                                 dist * std::cos(el) * std::sin(az),
                                                 dist * std::sin(el)),
                                 Eigen::Vector3d(0, 0, 0.05)));
  return scene;
}

// Pixels whose 5 x 5 neighbourhood has a single id in `ids` (no silhouette within 2 px).
cv::Mat StableMask(const cv::Mat& ids) {
  cv::Mat lo, hi;
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5));
  cv::erode(ids, lo, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  cv::dilate(ids, hi, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  return lo == hi;
}

// Pixels whose 3 x 3 neighbourhood holds no depth step above max_step_m (in metres): a
// pixel centre on the silhouette of a part of an object in front of another part of the
// same object (same instance id) falls on either side of that edge depending on the
// renderer's edge rule and float rounding (GL's top-left rule vs Embree's watertight
// ray-triangle test), like a pixel on the boundary between two instances.
cv::Mat DepthSmoothMask(const cv::Mat& depth, double max_step_m) {
  cv::Mat lo, hi;
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  cv::erode(depth, lo, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  cv::dilate(depth, hi, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  return (hi - lo) <= max_step_m;
}

TEST(GlRasterizer, AgreesWithEmbreeRayCasterOnRandomScenes) {
  ModelLibrary lib = TestLibrary();
  GlRasterizer gl(lib);
  Renderer rc(lib);
  RenderOptions opt;
  opt.threads = 2;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const Scene scene = RandomScene(seed);
    const CameraSpec& cam = scene.cameras[0];
    rc.SetScene(scene);
    const Frame ref = rc.Render(cam, opt);
    const GlFrame got = gl.Render(scene, cam);
    ASSERT_EQ(ref.image.depth.size(), got.depth.size());
    const cv::Mat stable = StableMask(ref.gt.instance_ids) & StableMask(got.instance_ids);
    int stable_px = 0, id_agree = 0, depth_px = 0, depth_bad = 0, object_px = 0;
    double max_err = 0, color_err = 0;
    for (int y = 0; y < got.depth.rows; ++y) {
      for (int x = 0; x < got.depth.cols; ++x) {
        if (!stable.at<std::uint8_t>(y, x)) continue;
        ++stable_px;
        const std::uint16_t a = ref.gt.instance_ids.at<std::uint16_t>(y, x);
        const std::uint16_t b = got.instance_ids.at<std::uint16_t>(y, x);
        if (a != b) continue;
        ++id_agree;
        const float za = ref.image.depth.at<float>(y, x), zb = got.depth.at<float>(y, x);
        if (za > 0 && zb > 0) {
          ++depth_px;
          if (a > 0) ++object_px;
          const double e = std::abs(za - zb);
          max_err = std::max(max_err, e);
          if (e > 0.5e-3) ++depth_bad;
          const cv::Vec3b ca = ref.image.color.at<cv::Vec3b>(y, x);
          const cv::Vec3b cb = got.color.at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) color_err += std::abs(int(ca[c]) - int(cb[c]));
        }
      }
    }
    const double agree = static_cast<double>(id_agree) / std::max(1, stable_px);
    std::printf("seed %d: stable %d, id agreement %.5f, depth px %d (objects %d), max |dz| "
                "%.3g m, mean |dcolour| %.3f\n",
                static_cast<int>(seed), stable_px, agree, depth_px, object_px, max_err,
                color_err / std::max(1, 3 * depth_px));
    EXPECT_GT(stable_px, 100000) << "seed " << seed;
    EXPECT_GT(object_px, 1000) << "seed " << seed;
    EXPECT_GT(agree, 0.99) << "seed " << seed;
    EXPECT_EQ(depth_bad, 0) << "seed " << seed << ": max |dz| = " << max_err;
    EXPECT_LT(color_err / std::max(1, 3 * depth_px), 2.0) << "seed " << seed;
  }
}

TEST(GlRasterizer, AgreesWithEmbreeOnBuiltinTexturedModels) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  std::vector<int> ids;  // the table-top catalogue (1-17) and paper 004's items (50-58); not 002's shapes
  for (int id : lib.Ids())
    if (id <= 17 || id >= 50) ids.push_back(id);
  ASSERT_FALSE(ids.empty());
  GlRasterizer gl(lib);
  Renderer rc(lib);
  RenderOptions opt;
  opt.threads = 2;
  for (std::uint64_t seed = 20; seed < 23; ++seed) {
    RandomStream rng(seed);
    Scene scene = RandomScene(seed);
    scene.support.texture = "wood";
    for (ObjectInstance& inst : scene.instances) {
      inst.obj_id = ids[rng.UniformInt(0, static_cast<int>(ids.size()) - 1)];
      inst.world_from_obj.translation().z() = 0.0;  // builtin objects rest on z = 0
      inst.world_from_obj.linear() =
          Eigen::AngleAxisd(rng.Uniform(0, 2 * M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    const CameraSpec& cam = scene.cameras[0];
    rc.SetScene(scene);
    const Frame ref = rc.Render(cam, opt);
    const GlFrame got = gl.Render(scene, cam);
    // Away from instance boundaries and from depth steps inside one instance (the
    // composite items, e.g. 57's housing in front of its base: 12 mm steps).
    const cv::Mat stable = StableMask(ref.gt.instance_ids) & StableMask(got.instance_ids) &
                           DepthSmoothMask(ref.image.depth, 5e-3) & DepthSmoothMask(got.depth, 5e-3);
    int stable_px = 0, agree = 0, depth_px = 0, bad = 0;
    double max_err = 0, color_err = 0;
    for (int y = 0; y < got.depth.rows; ++y) {
      for (int x = 0; x < got.depth.cols; ++x) {
        if (!stable.at<std::uint8_t>(y, x)) continue;
        ++stable_px;
        if (ref.gt.instance_ids.at<std::uint16_t>(y, x) != got.instance_ids.at<std::uint16_t>(y, x))
          continue;
        ++agree;
        const float za = ref.image.depth.at<float>(y, x), zb = got.depth.at<float>(y, x);
        if (!(za > 0 && zb > 0)) continue;
        ++depth_px;
        max_err = std::max(max_err, static_cast<double>(std::abs(za - zb)));
        if (std::abs(za - zb) > 0.5e-3) ++bad;
        const cv::Vec3b ca = ref.image.color.at<cv::Vec3b>(y, x);
        const cv::Vec3b cb = got.color.at<cv::Vec3b>(y, x);
        for (int c = 0; c < 3; ++c) color_err += std::abs(int(ca[c]) - int(cb[c]));
      }
    }
    const double mean_color = color_err / std::max(1, 3 * depth_px);
    std::printf("builtin seed %d: id agreement %.5f, max |dz| %.3g m, mean |dcolour| %.3f\n",
                static_cast<int>(seed), static_cast<double>(agree) / std::max(1, stable_px),
                max_err, mean_color);
    EXPECT_GT(stable_px, 100000);
    EXPECT_GT(static_cast<double>(agree) / std::max(1, stable_px), 0.99);
    EXPECT_EQ(bad, 0) << "max |dz| = " << max_err;
    EXPECT_LT(mean_color, 2.0);
  }
}

}  // namespace
}  // namespace testbed
