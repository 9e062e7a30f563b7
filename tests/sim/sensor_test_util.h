#pragma once
// Fixtures of the sensor tests: a grey plane seen head-on, a box in front of it.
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
