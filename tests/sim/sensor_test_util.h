#pragma once
// Fixtures of the sensor tests: a grey plane seen head-on, a box in front of it.
#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "models/procedural.h"
#include "scenes/scene.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed {
namespace sensor_test {

// Camera `h` metres above a 12 x 12 m plain grey plane, looking straight down (camera x =
// world x, image rows along -world y). No lights, ambient 1: rendered colour = albedo.
inline Scene PlaneScene(double h, float grey = 0.6f) {
  Scene s;
  s.name = "plane";
  s.support.size_x = s.support.size_y = 12;
  s.support.texture = "plain";
  s.support.color = Eigen::Vector3f(grey, grey, grey);
  s.lights.clear();
  s.ambient = 1.0;
  CameraSpec c;
  c.world_from_cam = LookAt({0, 0, h}, {0, 0, 0}, Eigen::Vector3d::UnitY());
  c.max_depth_m = 20;
  s.cameras = {c};
  return s;
}

inline ModelLibrary BoxLibrary(float size) {
  ModelLibrary lib;
  Model m;
  m.id = 1;
  m.name = "test_box";
  m.category = "box";
  m.source = "builtin";
  m.mesh = MakeBox(Eigen::Vector3f(size, size, size));
  if (m.mesh.materials.empty()) m.mesh.materials = {Material{}};
  lib.Add(std::move(m));
  return lib;
}

// Box of edge `size` standing on the plane (top face `size` above it).
inline Scene BoxScene(double h, float size) {
  Scene s = PlaneScene(h);
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj = Eigen::Isometry3d::Identity();
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, size / 2.0);
  s.instances = {inst};
  return s;
}

// Two 2 x 2 m grey walls meeting at a right angle along the world z axis (x = 0 and
// y = 0, both for x, y >= 0): a concave corner. Normals face the inside.
inline ModelLibrary CornerLibrary() {
  Mesh m;
  const auto quad = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                        const Eigen::Vector3f& c, const Eigen::Vector3f& d,
                        const Eigen::Vector3f& n) {
    const int base = static_cast<int>(m.positions.size());
    for (const auto& p : {a, b, c, d}) {
      m.positions.push_back(p);
      m.normals.push_back(n);
    }
    m.triangles.emplace_back(base, base + 1, base + 2);
    m.triangles.emplace_back(base, base + 2, base + 3);
  };
  quad({0, 0, 0}, {0, 2, 0}, {0, 2, 2}, {0, 0, 2}, {1, 0, 0});
  quad({0, 0, 0}, {0, 0, 2}, {2, 0, 2}, {2, 0, 0}, {0, 1, 0});
  Material mat;
  mat.base_color = {0.8f, 0.8f, 0.8f};
  m.materials = {mat};
  ModelLibrary lib;
  Model model;
  model.id = 1;
  model.name = "corner";
  model.category = "test";
  model.source = "builtin";
  model.mesh = std::move(m);
  lib.Add(std::move(model));
  return lib;
}

// The preset at half its resolution (4x cheaper, same physics; the multipath tests).
inline SensorPreset HalfRes(SensorPreset p) {
  CameraIntrinsics& in = *p.intrinsics;
  in.width /= 2;
  in.height /= 2;
  in.fx /= 2;
  in.fy /= 2;
  in.cx = (in.cx + 0.5) / 2 - 0.5;
  in.cy = (in.cy + 0.5) / 2 - 0.5;
  return p;
}

// CornerLibrary's corner alone under ambient light 1 (no support, no lights), and the
// camera that looks at it from 1.7 m along its bisector, 1 m above the floor.
inline Scene CornerScene() {
  Scene s;
  s.support.enabled = false;
  s.lights.clear();
  s.ambient = 1.0;
  ObjectInstance inst;
  inst.obj_id = 1;
  s.instances = {inst};
  return s;
}
inline CameraSpec CornerCamera() {
  CameraSpec cam;
  cam.world_from_cam = LookAt({1.2, 1.2, 1.0}, {0, 0, 1.0}, Eigen::Vector3d::UnitZ());
  cam.max_depth_m = 20;
  return cam;
}

// The one-bounce indirect / direct irradiance ratio at the point `xi` (world) of one wall
// of CornerLibrary's corner, lit by a point emitter at `emitter` (world): the other wall
// (2 x 2 m, IR reflectance rho) as a Lambertian reflector of the emitter's irradiance
// E = cos / r^2, integrated numerically (log grid away from the corner line, sinh grid
// in height around xi): rho / E_i * integral E_j cos_i cos_j / (pi d^2) dA_j. For a
// point on the line of an infinite corner lit evenly it is rho / 2 (the form factor of a
// perpendicular half-plane).
inline double CornerIndirectRatio(const Eigen::Vector3d& xi, const Eigen::Vector3d& emitter, double rho) {
  const bool on_a = std::fabs(xi.x()) < std::fabs(xi.y());  // wall A: x = 0, normal +x
  const Eigen::Vector3d ni = on_a ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d nj = on_a ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  const auto E = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    const Eigen::Vector3d v = emitter - p;
    const double r = v.norm();
    return std::fabs(v.dot(n)) / (r * r * r);
  };
  const int ns = 2000, nz = 2000;
  std::vector<double> s(ns + 1), z(nz + 1);
  for (int k = 0; k <= ns; ++k) s[k] = 1e-7 * std::pow(2.0 / 1e-7, static_cast<double>(k) / ns);
  const double a = 1e-4, lo = std::asinh((0 - xi.z()) / a), hi = std::asinh((2 - xi.z()) / a);
  for (int k = 0; k <= nz; ++k) z[k] = xi.z() + a * std::sinh(lo + (hi - lo) * k / nz);
  double sum = 0;
  for (int i = 0; i < ns; ++i) {
    const double sc = 0.5 * (s[i] + s[i + 1]), ds = s[i + 1] - s[i];
    for (int j = 0; j < nz; ++j) {
      const double zc = 0.5 * (z[j] + z[j + 1]), dz = z[j + 1] - z[j];
      const Eigen::Vector3d p = on_a ? Eigen::Vector3d(sc, 0, zc) : Eigen::Vector3d(0, sc, zc);
      const Eigen::Vector3d d = p - xi;
      const double d2 = d.squaredNorm(), dist = std::sqrt(d2);
      const double ci = ni.dot(d) / dist, cj = -nj.dot(d) / dist;
      if (ci > 0 && cj > 0) sum += E(p, nj) * ci * cj / (M_PI * d2) * ds * dz;
    }
  }
  return rho * sum / E(xi, ni);
}

// Std of the residual of a least-squares plane z = a + b u + c v over valid pixels of
// the window [x0, x1) x [y0, y1).
inline double PlaneResidualStd(const cv::Mat& depth, int x0, int y0, int x1, int y1,
                               int* n_out = nullptr) {
  cv::Mat A(0, 3, CV_64F), b(0, 1, CV_64F);
  std::vector<double> rows;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const float z = depth.at<float>(y, x);
      if (!(z > 0)) continue;
      cv::Mat r = (cv::Mat_<double>(1, 3) << 1, x, y);
      A.push_back(r);
      b.push_back(static_cast<double>(z));
    }
  if (n_out) *n_out = A.rows;
  if (A.rows < 10) return -1;
  cv::Mat sol;
  cv::solve(A, b, sol, cv::DECOMP_SVD);
  cv::Mat res = b - A * sol;
  return std::sqrt(res.dot(res) / (A.rows - 3));
}

inline std::string ReasonCounts(const cv::Mat& reason) {
  std::string s;
  for (int k = 0; k < kNumDepthInvalid; ++k)
    s += std::string(DepthInvalidName(static_cast<DepthInvalid>(k))) + "=" +
         std::to_string(cv::countNonZero(reason == k)) + " ";
  return s;
}

}  // namespace sensor_test
}  // namespace testbed
