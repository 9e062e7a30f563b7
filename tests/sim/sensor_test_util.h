#pragma once
// Fixtures of the sensor tests: the fidelity scenes and measures (sim/fidelity.h: a grey
// plane head-on or tilted, a box before it, a concave corner) and test-only helpers.
#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/fidelity.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed {
namespace sensor_test {

using namespace fidelity;  // sensor_test::PlaneScene etc.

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
