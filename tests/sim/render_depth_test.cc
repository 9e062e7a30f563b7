// Renderer (sim/renderer.h): depth against closed forms (plane, sphere, box) at random
// poses, texture lookup on a fronto-parallel quad, determinism across thread counts,
// errors on unknown model ids, build statistics.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <opencv2/core.hpp>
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
using test_meshes::Quad;

Mesh Icosphere(float r, int level) {
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  std::vector<Eigen::Vector3f> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                    {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                    {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int id = static_cast<int>(v.size()) - 1;
      mid.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> nf;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                c = midpoint(tri[2], tri[0]);
      nf.emplace_back(tri[0], a, c);
      nf.emplace_back(tri[1], b, a);
      nf.emplace_back(tri[2], c, b);
      nf.emplace_back(a, b, c);
    }
    f = std::move(nf);
  }
  Mesh m;
  for (const auto& p : v) {
    m.positions.push_back(r * p);
    m.normals.push_back(p);
  }
  m.triangles = f;
  m.materials = {Material{}};
  return m;
}

Scene BareScene() {
  Scene s;
  s.support.enabled = false;
  s.lights.clear();
  s.ambient = 1.0;
  return s;
}

Eigen::Isometry3d RandomPose(RandomStream& rng, const Eigen::Vector3d& centre, double spread) {
  Eigen::Vector3d axis(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
  if (axis.norm() < 1e-3) axis = Eigen::Vector3d::UnitZ();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(rng.Uniform(-3.14, 3.14), axis.normalized()).toRotationMatrix();
  T.translation() = centre + Eigen::Vector3d(rng.Uniform(-spread, spread),
                                             rng.Uniform(-spread, spread),
                                             rng.Uniform(-spread, spread));
  return T;
}

// Ray of pixel (u, v) in the world: origin and direction with camera z component 1.
void PixelRay(const CameraSpec& cam, int u, int v, Eigen::Vector3d* o, Eigen::Vector3d* d) {
  const auto& in = cam.intrinsics;
  const Eigen::Vector3d dc((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0);
  *o = cam.world_from_cam.translation();
  *d = cam.world_from_cam.rotation() * dc;
}

RenderOptions DepthOnly() {
  RenderOptions o;
  o.color = false;
  o.ground_truth = false;
  return o;
}

TEST(RenderDepth, PlaneMatchesClosedForm) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, Quad(3.0f, 3.0f)));
  Renderer r(lib);
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    RandomStream rng(seed);
    Scene s = BareScene();
    ObjectInstance inst;
    inst.obj_id = 1;
    inst.world_from_obj = RandomPose(rng, {0, 0, 0}, 0.05);
    // Keep the plane facing the camera reasonably (tilt < ~60 deg).
    const Eigen::Vector3d n = inst.world_from_obj.rotation().col(2);
    const Eigen::Vector3d eye = inst.world_from_obj.translation() + 1.2 * n +
                                Eigen::Vector3d(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3), 0);
    s.instances.push_back(inst);
    CameraSpec cam;
    cam.world_from_cam = LookAt(eye, inst.world_from_obj.translation(),
                                std::abs(n.z()) > 0.9 ? Eigen::Vector3d::UnitX()
                                                      : Eigen::Vector3d::UnitZ());
    r.SetScene(s);
    const Frame f = r.Render(cam, DepthOnly());
    ASSERT_EQ(f.image.depth.type(), CV_32F);
    const Eigen::Isometry3d obj_from_world = inst.world_from_obj.inverse();
    int compared = 0;
    double max_err = 0;
    for (int v = 0; v < cam.intrinsics.height; v += 3) {
      for (int u = 0; u < cam.intrinsics.width; u += 3) {
        Eigen::Vector3d o, d;
        PixelRay(cam, u, v, &o, &d);
        const Eigen::Vector3d oo = obj_from_world * o, dd = obj_from_world.rotation() * d;
        const double t = -oo.z() / dd.z();
        const Eigen::Vector3d p = oo + t * dd;
        const float z = f.image.depth.at<float>(v, u);
        if (t > 0 && std::abs(p.x()) < 1.49 && std::abs(p.y()) < 1.49) {
          max_err = std::max(max_err, std::abs(z - t));
          ++compared;
        } else if (!(t > 0) || std::abs(p.x()) > 1.51 || std::abs(p.y()) > 1.51) {
          EXPECT_EQ(z, 0.0f) << "pixel " << u << "," << v;
        }
      }
    }
    EXPECT_GT(compared, 1000) << "seed " << seed;
    EXPECT_LT(max_err, 1e-4) << "seed " << seed;
  }
}

TEST(RenderDepth, SphereMatchesClosedForm) {
  const float radius = 0.1f;
  ModelLibrary lib;
  lib.Add(MakeModel(1, Icosphere(radius, 5)));  // 20480 faces: mesh within ~20 um of sphere
  Renderer r(lib);
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    RandomStream rng(seed);
    Scene s = BareScene();
    ObjectInstance inst;
    inst.obj_id = 1;
    inst.world_from_obj = RandomPose(rng, {0, 0, 0.8}, 0.1);
    s.instances.push_back(inst);
    CameraSpec cam;  // at the origin looking along +z
    r.SetScene(s);
    const Frame f = r.Render(cam, DepthOnly());
    const Eigen::Vector3d c = inst.world_from_obj.translation();
    int compared = 0;
    double max_err = 0;
    for (int v = 0; v < cam.intrinsics.height; ++v) {
      for (int u = 0; u < cam.intrinsics.width; ++u) {
        Eigen::Vector3d o, d;
        PixelRay(cam, u, v, &o, &d);
        // |o + t d - c|^2 = r^2
        const double a = d.squaredNorm(), b = 2 * d.dot(o - c),
                     cc = (o - c).squaredNorm() - radius * radius;
        const double disc = b * b - 4 * a * cc;
        const float z = f.image.depth.at<float>(v, u);
        if (disc <= 0) {
          // Clear misses only (the mesh is inside the sphere).
          if (b * b - 4 * a * ((o - c).squaredNorm() - 1.01 * 1.01 * radius * radius) < 0) {
            EXPECT_EQ(z, 0.0f);
          }
          continue;
        }
        const double t = (-b - std::sqrt(disc)) / (2 * a);
        const Eigen::Vector3d p = o + t * d;
        const double cos_inc = std::abs((p - c).normalized().dot(d.normalized()));
        if (cos_inc < 0.3) continue;  // grazing: tessellation error grows as 1 / cos
        max_err = std::max(max_err, std::abs(z - t));
        ++compared;
      }
    }
    EXPECT_GT(compared, 2000) << "seed " << seed;
    EXPECT_LT(max_err, 1e-4) << "seed " << seed;
  }
}

TEST(RenderDepth, BoxMatchesClosedForm) {
  const Eigen::Vector3f size(0.12f, 0.08f, 0.2f);
  ModelLibrary lib;
  lib.Add(MakeModel(1, MakeBox(size)));
  Renderer r(lib);
  const Eigen::Vector3d h = size.cast<double>() / 2;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    RandomStream rng(seed);
    Scene s = BareScene();
    ObjectInstance inst;
    inst.obj_id = 1;
    inst.world_from_obj = RandomPose(rng, {0, 0, 0.6}, 0.08);
    s.instances.push_back(inst);
    CameraSpec cam;
    r.SetScene(s);
    const Frame f = r.Render(cam, DepthOnly());
    const Eigen::Isometry3d obj_from_world = inst.world_from_obj.inverse();
    int compared = 0;
    double max_err = 0;
    for (int v = 0; v < cam.intrinsics.height; ++v) {
      for (int u = 0; u < cam.intrinsics.width; ++u) {
        Eigen::Vector3d o, d;
        PixelRay(cam, u, v, &o, &d);
        const Eigen::Vector3d oo = obj_from_world * o, dd = obj_from_world.rotation() * d;
        double t0 = -1e30, t1 = 1e30;
        for (int k = 0; k < 3; ++k) {
          const double a = (-h[k] - oo[k]) / dd[k], b = (h[k] - oo[k]) / dd[k];
          t0 = std::max(t0, std::min(a, b));
          t1 = std::min(t1, std::max(a, b));
        }
        const float z = f.image.depth.at<float>(v, u);
        // Distance of the entry point to the nearest box edge (on its face).
        const Eigen::Vector3d p = oo + t0 * dd;
        std::array<double, 3> margin;
        for (int k = 0; k < 3; ++k) margin[k] = h[k] - std::abs(p[k]);
        std::sort(margin.begin(), margin.end());
        const double edge = margin[1];  // margin[0] ~ 0 is the face itself
        if (t0 < t1 && t0 > 0) {
          if (edge < 1e-4) continue;
          max_err = std::max(max_err, std::abs(z - t0));
          ++compared;
        } else if (t0 > t1 + 1e-3) {
          EXPECT_EQ(z, 0.0f) << "pixel " << u << "," << v;
        }
      }
    }
    EXPECT_GT(compared, 1000) << "seed " << seed;
    EXPECT_LT(max_err, 1e-4) << "seed " << seed;
  }
}

TEST(RenderDepth, DepthRangeInvalidates) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, Quad(2.0f, 2.0f)));
  Renderer r(lib);
  Scene s = BareScene();
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, 1.0);
  s.instances.push_back(inst);
  r.SetScene(s);
  CameraSpec cam;
  cam.max_depth_m = 0.9;
  Frame f = r.Render(cam, RenderOptions{});
  EXPECT_EQ(cv::countNonZero(f.image.depth), 0);
  ASSERT_EQ(f.gt.instances.size(), 1u);
  // BOP19: a pixel without valid depth still shows the object (in colour): visible.
  EXPECT_EQ(f.gt.instances[0].px_count_visib, 640 * 480);
  EXPECT_EQ(f.gt.instances[0].px_count_valid, 0);
  EXPECT_EQ(f.gt.instances[0].px_count_all, 1050 * 1050);  // 2 m at 1 m, f = 525
  cam.max_depth_m = 1.1;
  f = r.Render(cam, RenderOptions{});
  EXPECT_EQ(cv::countNonZero(f.image.depth), 640 * 480);
  EXPECT_EQ(f.gt.instances[0].px_count_visib, 640 * 480);
  // RawDepth: ray distance, not z.
  const cv::Mat raw = r.RawDepth(cam, 1);
  const double corner = std::sqrt(std::pow(319.5 / 525, 2) + std::pow(239.5 / 525, 2) + 1);
  EXPECT_NEAR(raw.at<float>(0, 0), corner, 1e-5);
  EXPECT_NEAR(raw.at<float>(240, 320), std::sqrt(1 + std::pow(0.5 / 525, 2) * 2), 1e-5);
}

TEST(RenderColor, TexturedQuadMatchesTexture) {
  auto tex = std::make_shared<Texture>();
  tex->width = 16;
  tex->height = 12;
  RandomStream rng(42);
  for (int i = 0; i < 16 * 12 * 3; ++i) tex->rgb.push_back(static_cast<std::uint8_t>(rng.UniformInt(0, 255)));
  Mesh q = Quad(0.4f, 0.3f);
  q.materials[0].base_color = {1, 1, 1};
  q.materials[0].texture = tex;
  ModelLibrary lib;
  lib.Add(MakeModel(1, q));
  Renderer r(lib);
  Scene s = BareScene();
  s.background = {0, 0, 0};
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj.translation() = Eigen::Vector3d(0.01, -0.02, 1.0);
  s.instances.push_back(inst);
  r.SetScene(s);
  CameraSpec cam;
  const Frame f = r.Render(cam, RenderOptions{});
  ASSERT_EQ(f.image.color.type(), CV_8UC3);
  int compared = 0, max_diff = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      Eigen::Vector3d o, d;
      PixelRay(cam, u, v, &o, &d);
      const Eigen::Vector3d p = o + d * (1.0 / d.z()) - Eigen::Vector3d(0.01, -0.02, 0);
      const double uu = p.x() / 0.4 + 0.5, vv = p.y() / 0.3 + 0.5;
      const cv::Vec3b c = f.image.color.at<cv::Vec3b>(v, u);
      if (uu < 0.002 || uu > 0.998 || vv < 0.002 || vv > 0.998) {
        if (uu < -0.01 || uu > 1.01 || vv < -0.01 || vv > 1.01) {
          EXPECT_EQ(c, cv::Vec3b(0, 0, 0));
        }
        continue;
      }
      const Eigen::Vector3f e = tex->Sample(static_cast<float>(uu), static_cast<float>(vv)) * 255.0f;
      for (int ch = 0; ch < 3; ++ch) {
        max_diff = std::max(max_diff, std::abs(static_cast<int>(c[2 - ch]) - static_cast<int>(std::lround(e[ch]))));
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 10000);
  EXPECT_LE(max_diff, 2);
}

TEST(RenderColor, LambertAndShadows) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, MakeBox({0.1f, 0.1f, 0.1f})));
  Renderer r(lib);
  Scene s;
  s.support.texture = "plain";
  s.ambient = 0.2;
  s.lights = {Light{}};
  s.lights[0].direction = {1, 0, -1};  // 45 deg towards +x
  s.lights[0].intensity = 0.6;
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, 0.2);  // floating box
  s.instances.push_back(inst);
  CameraSpec cam;
  cam.world_from_cam = LookAt({0.0, -0.001, 1.0}, {0, 0, 0}, Eigen::Vector3d::UnitY());
  r.SetScene(s);
  auto pixel_of = [&](const Eigen::Vector3d& w) {
    const Eigen::Vector3d c = cam.world_from_cam.inverse() * w;
    return cv::Point(static_cast<int>(std::lround(525 * c.x() / c.z() + 319.5)),
                     static_cast<int>(std::lround(525 * c.y() / c.z() + 239.5)));
  };
  RenderOptions o;
  const Frame lit = r.Render(cam, o);
  o.shadows = true;
  const Frame shadowed = r.Render(cam, o);
  // The box's shadow falls around (0.2, 0, 0) on the table; (-0.2, 0, 0) stays lit.
  const cv::Point in_shadow = pixel_of({0.2, 0, 0}), outside = pixel_of({-0.2, 0, 0});
  const cv::Vec3b a = lit.image.color.at<cv::Vec3b>(in_shadow);
  const cv::Vec3b b = shadowed.image.color.at<cv::Vec3b>(in_shadow);
  EXPECT_EQ(lit.image.color.at<cv::Vec3b>(outside), shadowed.image.color.at<cv::Vec3b>(outside));
  EXPECT_EQ(a, lit.image.color.at<cv::Vec3b>(outside));  // same shading without shadows
  // In shadow only the ambient term remains: 0.2 / (0.2 + 0.6 cos 45deg).
  const double expected = 0.2 / (0.2 + 0.6 * std::sqrt(0.5));
  for (int ch = 0; ch < 3; ++ch) {
    if (a[ch] > 40) {
      EXPECT_NEAR(static_cast<double>(b[ch]) / a[ch], expected, 0.02);
    }
  }
  // Top face of the box: base colour 0.8 * (0.2 + 0.6 cos 45deg).
  const cv::Vec3b top = lit.image.color.at<cv::Vec3b>(pixel_of({0, 0, 0.25}));
  EXPECT_NEAR(top[1], 0.8 * (0.2 + 0.6 * std::sqrt(0.5)) * 255, 1.5);
  EXPECT_EQ(lit.gt.instance_ids.at<std::uint16_t>(pixel_of({0, 0, 0.25})), 1);
  EXPECT_EQ(lit.gt.instance_ids.at<std::uint16_t>(outside), 0);
}

TEST(RenderDeterminism, OneVsTwoThreadsByteIdentical) {
  ModelLibrary lib;
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = 32;
  RandomStream trng(3);
  for (int i = 0; i < 32 * 32 * 3; ++i) tex->rgb.push_back(static_cast<std::uint8_t>(trng.UniformInt(0, 255)));
  Mesh sphere = Icosphere(0.05f, 3);
  sphere.uvs.resize(sphere.positions.size());
  for (std::size_t i = 0; i < sphere.positions.size(); ++i) {
    sphere.uvs[i] = {sphere.positions[i].x() * 10, sphere.positions[i].y() * 10};
  }
  sphere.materials[0].texture = tex;
  lib.Add(MakeModel(1, sphere));
  lib.Add(MakeModel(2, MakeBox({0.1f, 0.06f, 0.04f})));
  Renderer r(lib);
  Scene s;
  s.support.texture = "wood";
  s.shadows = true;
  RandomStream rng(11);
  for (int k = 0; k < 8; ++k) {
    ObjectInstance inst;
    inst.obj_id = 1 + k % 2;
    inst.world_from_obj = RandomPose(rng, {0, 0, 0.06}, 0.15);
    s.instances.push_back(inst);
  }
  r.SetScene(s);
  CameraSpec cam;
  cam.world_from_cam = LookAt({0.3, -0.5, 0.5}, {0, 0, 0});
  RenderOptions o;
  o.normals = true;
  o.object_coords = true;
  o.threads = 1;
  const Frame a = r.Render(cam, o);
  o.threads = 2;
  const Frame b = r.Render(cam, o);
  auto same = [](const cv::Mat& x, const cv::Mat& y) {
    if (x.size() != y.size() || x.type() != y.type() || x.empty()) return false;
    for (int row = 0; row < x.rows; ++row) {
      if (std::memcmp(x.ptr(row), y.ptr(row), x.cols * x.elemSize()) != 0) return false;
    }
    return true;
  };
  EXPECT_TRUE(same(a.image.depth, b.image.depth));
  EXPECT_TRUE(same(a.image.color, b.image.color));
  EXPECT_TRUE(same(a.gt.instance_ids, b.gt.instance_ids));
  EXPECT_TRUE(same(a.gt.normals, b.gt.normals));
  EXPECT_TRUE(same(a.gt.object_coords, b.gt.object_coords));
  ASSERT_EQ(a.gt.instances.size(), b.gt.instances.size());
  int visible = 0;
  for (std::size_t k = 0; k < a.gt.instances.size(); ++k) {
    const InstanceGt &x = a.gt.instances[k], &y = b.gt.instances[k];
    EXPECT_TRUE(same(x.mask, y.mask));
    EXPECT_TRUE(same(x.mask_visib, y.mask_visib));
    EXPECT_EQ(x.px_count_all, y.px_count_all);
    EXPECT_EQ(x.px_count_visib, y.px_count_visib);
    EXPECT_EQ(x.px_count_valid, y.px_count_valid);
    EXPECT_EQ(x.bbox_obj, y.bbox_obj);
    EXPECT_EQ(x.bbox_visib, y.bbox_visib);
    visible += x.px_count_visib > 0;
  }
  EXPECT_GT(visible, 2);
  // RawDepth too.
  EXPECT_TRUE(same(r.RawDepth(cam, 1), r.RawDepth(cam, 2)));
}

TEST(RenderErrors, UnknownModelIdThrowsWithId) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, MakeBox({0.1f, 0.1f, 0.1f})));
  Renderer r(lib);
  Scene s = BareScene();
  s.instances.push_back({1, Eigen::Isometry3d::Identity(), true});
  s.instances.push_back({4711, Eigen::Isometry3d::Identity(), true});
  try {
    r.SetScene(s);
    FAIL() << "SetScene accepted unknown model id";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("4711"), std::string::npos) << e.what();
  }
  EXPECT_THROW(r.Render(CameraSpec{}, RenderOptions{}), std::logic_error);  // no scene yet
  s.instances.pop_back();
  r.SetScene(s);
  EXPECT_NO_THROW(r.Render(CameraSpec{}, RenderOptions{}));
}

TEST(RenderStats, CountsAndReuse) {
  ModelLibrary lib;
  lib.Add(MakeModel(1, Icosphere(0.05f, 3)));  // 1280
  lib.Add(MakeModel(2, MakeBox({0.1f, 0.1f, 0.1f})));  // 12
  Renderer r(lib);
  Scene s = BareScene();
  for (int k = 0; k < 5; ++k) s.instances.push_back({1 + k % 2, Eigen::Isometry3d::Identity(), true});
  r.SetScene(s);
  BuildStats st = r.Stats();
  EXPECT_EQ(st.triangles, 1292u);
  EXPECT_EQ(st.instances, 5u);
  EXPECT_GT(st.bvh_bytes, 1292u * 3 * 4);
  EXPECT_GT(st.build_ms, 0.0);
  s.instances.resize(1);
  r.SetScene(s);
  st = r.Stats();
  EXPECT_EQ(st.triangles, 1280u);
  EXPECT_EQ(st.instances, 1u);
}

}  // namespace
}  // namespace testbed
