#pragma once
// The hand-made scenes and the measurements of the sensor fidelity table (assets/doc/SENSORS.md
// section 7, issue 18): a matte grey plane head-on or tilted, a box before it, a concave
// corner; the residual std of a plane fit and the box edge's jitter and projector shadow.
// One copy for tools/sensor_fidelity (the table) and the tests that hold the sensors to it.
//
//   Renderer r(lib);  r.SetScene(fidelity::PlaneScene(2.0));
//   const fidelity::PlaneFit fit = fidelity::FitInversePlane(frame.image.depth, {120, 90, 400, 300});
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "models/model_library.h"
#include "scenes/scene.h"

namespace testbed {
struct SensorFrame;

namespace fidelity {

// Camera `h` metres above a 12 x 12 m plain grey plane, looking straight down (camera x =
// world x, image rows along -world y). No lights, ambient 1: rendered colour = albedo.
Scene PlaneScene(double h, float grey = 0.6f);

// PlaneScene(dist_m) seen from `dist_m` away with the camera axis at `tilt_deg` from the
// plane's normal (tilted about the camera x axis: depth changes along the image rows).
Scene TiltedPlaneScene(double dist_m, double tilt_deg);

// A library of one matte grey cube of edge `size` (id 1).
ModelLibrary BoxLibrary(float size);

// Box of edge `size` standing on the plane (top face `size` above it).
Scene BoxScene(double h, float size);

// Two 2 x 2 m grey walls meeting at a right angle along the world z axis (x = 0 and
// y = 0, both for x, y >= 0): a concave corner. Normals face the inside.
ModelLibrary CornerLibrary();

// CornerLibrary's corner alone under ambient light 1 (no support, no lights).
Scene CornerScene();

// The camera that looks at CornerScene's corner from 1.7 m along its bisector, 1 m above the floor.
CameraSpec CornerCamera();

// The one-bounce indirect / direct irradiance ratio at the point `xi` (world) of one wall
// of CornerLibrary's corner, lit by a point emitter at `emitter` (world): the other wall
// (2 x 2 m, IR reflectance rho) as a Lambertian reflector of the emitter's irradiance
// E = cos / r^2, integrated numerically (log grid away from the corner line, sinh grid
// in height around xi): rho / E_i * integral E_j cos_i cos_j / (pi d^2) dA_j. For a
// point on the line of an infinite corner lit evenly it is rho / 2 (the form factor of a
// perpendicular half-plane).
double CornerIndirectRatio(const Eigen::Vector3d& xi, const Eigen::Vector3d& emitter, double rho);

// The residual of the plane 1 / z = a + b u + c v (exact for any plane under a pinhole; a
// z-plane fit is not, on a tilted plane) over the valid pixels of `win`, residuals turned
// into depth by z^2.
struct PlaneFit {
  double sigma_m = -1;  // residual std, metres; -1 with fewer than min_points valid pixels
  int valid = 0;        // valid (depth > 0) pixels of the window
  double fill = 0;      // valid / window area
};
PlaneFit FitInversePlane(const cv::Mat& depth, const cv::Rect& win, int min_points = 20);

// A box's right (non-shadow) edge and the projector shadow on its left, per image row of
// [row0, row1) (kinect_v1 geometry: BoxScene seen head-on): the measured edge column minus
// the true one (depth_exact), for rows where both exist, and the row's projector-shadow
// pixels in the columns [shadow_x0, split_x). The edge is the last column in
// [split_x, x_end) whose depth is below `near_m` (the box top).
struct BoxEdge {
  std::vector<double> offset_px;  // measured - true edge column, per row with both
  std::vector<double> shadow_px;  // projector-shadow pixels in [shadow_x0, split_x), per row
  int rows_without_true_edge = 0;
};
BoxEdge MeasureBoxEdge(const SensorFrame& f, int row0, int row1, int shadow_x0 = 100, int split_x = 320,
                       int x_end = 600, float near_m = 1.15f);

}  // namespace fidelity
}  // namespace testbed
