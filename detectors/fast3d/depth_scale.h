#pragma once
// Paper 001 III-A: the scale-depth function y = a x + b (y: millimetres of the scene per
// image pixel at depth x millimetres; the paper's Kinect: a = 0.001716, b = 0.2735), the
// scale of a neighbourhood relative to a reference depth (eq. 2) and the neighbourhood
// size omega_i = int(omega_0 * scale + 0.5) (III-B). CalibrateDepthScale repeats the
// paper's calibration in the simulator: a square plate of known size imaged by a sensor at
// several depths, y = side / sqrt(plate pixels), least-squares line. For a pinhole camera
// y = x / f, so a fit on ideal depth gives a = 1 / f, b = 0.
//
//   DepthScaleFunction f;                       // the paper's line
//   int omega_px = f.NeighbourhoodPx(1000.0);   // 25 px at 1700 mm -> 40 px at 1 m
//   DepthScaleFit fit = CalibrateDepthScale(LoadSensorPreset("ideal"), intrinsics, {});
#include <vector>

#include "core/camera.h"
#include "sim/sensor.h"

namespace testbed::fast3d {

struct DepthScaleFunction {
  double a = 0.001716;  // mm per pixel per mm of depth
  double b = 0.2735;    // mm per pixel
  double MmPerPixel(double depth_mm) const { return a * depth_mm + b; }
  // Eq. 2: y(depth0) / y(depth).
  double Scale(double depth0_mm, double depth_mm) const { return MmPerPixel(depth0_mm) / MmPerPixel(depth_mm); }
  // III-B: omega_i = int(omega0 * scale + 0.5), reference omega0 at depth0.
  int NeighbourhoodPx(double depth_mm, double omega0_px = 25, double depth0_mm = 1700) const {
    return static_cast<int>(omega0_px * Scale(depth0_mm, depth_mm) + 0.5);
  }
};

struct DepthScaleCalibrationOptions {
  std::vector<double> depths_m = {0.8, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0};
  double plate_side_m = 0.3;  // the object of known size
  unsigned long long seed = 1;  // sensor noise
};

struct DepthScaleFit {
  DepthScaleFunction function;
  std::vector<double> depth_mm, mm_per_pixel;  // the samples (depths the plate was seen at)
  double rms_mm_per_pixel = 0;                 // residual of the line
};

// Throws std::runtime_error when fewer than two depths show the plate.
DepthScaleFit CalibrateDepthScale(const SensorPreset& sensor, const CameraIntrinsics& intrinsics,
                                  const DepthScaleCalibrationOptions& options = {});

}  // namespace testbed::fast3d
