#include "sim/fidelity.h"

#include <Eigen/Geometry>
#include <cmath>
#include <utility>

#include "models/primitives.h"
#include "models/procedural.h"
#include "sim/sensor.h"

namespace testbed {
namespace fidelity {

Scene PlaneScene(double h, float grey) {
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

Scene TiltedPlaneScene(double dist_m, double tilt_deg) {
  Scene s = PlaneScene(dist_m);
  const double t = tilt_deg * M_PI / 180;
  s.cameras[0].world_from_cam =
      LookAt({0, -dist_m * std::sin(t), dist_m * std::cos(t)}, {0, 0, 0}, Eigen::Vector3d::UnitY());
  return s;
}

ModelLibrary BoxLibrary(float size) {
  Mesh box = MakeBox(Eigen::Vector3f(size, size, size));
  if (box.materials.empty()) box.materials = {Material{}};
  ModelLibrary lib;
  lib.Add(BuiltinModel(1, "test_box", "box", std::move(box)));
  return lib;
}

Scene BoxScene(double h, float size) {
  Scene s = PlaneScene(h);
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj = Eigen::Isometry3d::Identity();
  inst.world_from_obj.translation() = Eigen::Vector3d(0, 0, size / 2.0);
  s.instances = {inst};
  return s;
}

ModelLibrary CornerLibrary() {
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
  lib.Add(BuiltinModel(1, "corner", "test", std::move(m)));
  return lib;
}

Scene CornerScene() {
  Scene s;
  s.support.enabled = false;
  s.lights.clear();
  s.ambient = 1.0;
  ObjectInstance inst;
  inst.obj_id = 1;
  s.instances = {inst};
  return s;
}

CameraSpec CornerCamera() {
  CameraSpec cam;
  cam.world_from_cam = LookAt({1.2, 1.2, 1.0}, {0, 0, 1.0}, Eigen::Vector3d::UnitZ());
  cam.max_depth_m = 20;
  return cam;
}

double CornerIndirectRatio(const Eigen::Vector3d& xi, const Eigen::Vector3d& emitter, double rho) {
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

PlaneFit FitInversePlane(const cv::Mat& depth, const cv::Rect& win, int min_points) {
  PlaneFit fit;
  cv::Mat A(0, 3, CV_64F), b(0, 1, CV_64F);
  std::vector<double> z2;
  for (int y = win.y; y < win.y + win.height; ++y)
    for (int x = win.x; x < win.x + win.width; ++x) {
      const float z = depth.at<float>(y, x);
      if (!(z > 0)) continue;
      A.push_back(cv::Mat((cv::Mat_<double>(1, 3) << 1, x, y)));
      b.push_back(1.0 / z);
      z2.push_back(static_cast<double>(z) * z);
    }
  fit.valid = A.rows;
  fit.fill = static_cast<double>(A.rows) / win.area();
  if (A.rows < std::max(4, min_points)) return fit;
  cv::Mat sol;
  cv::solve(A, b, sol, cv::DECOMP_SVD);
  const cv::Mat res = b - A * sol;
  double ss = 0;
  for (int i = 0; i < res.rows; ++i) ss += std::pow(res.at<double>(i) * z2[i], 2);
  fit.sigma_m = std::sqrt(ss / (res.rows - 3));
  return fit;
}

BoxEdge MeasureBoxEdge(const SensorFrame& f, int row0, int row1, int shadow_x0, int split_x, int x_end,
                       float near_m) {
  BoxEdge e;
  for (int y = row0; y < row1; ++y) {
    int xe = -1, xm = -1, sh = 0;
    for (int x = split_x; x < x_end; ++x) {
      const float ze = f.depth_exact.at<float>(y, x), zm = f.frame.image.depth.at<float>(y, x);
      if (ze > 0 && ze < near_m) xe = x;
      if (zm > 0 && zm < near_m) xm = x;
    }
    for (int x = shadow_x0; x < split_x; ++x)
      sh += f.invalid_reason.at<std::uint8_t>(y, x) == static_cast<int>(DepthInvalid::kProjectorShadow);
    if (xe < 0) ++e.rows_without_true_edge;
    if (xe >= 0 && xm >= 0) e.offset_px.push_back(xm - xe);
    e.shadow_px.push_back(sh);
  }
  return e;
}

}  // namespace fidelity
}  // namespace testbed
