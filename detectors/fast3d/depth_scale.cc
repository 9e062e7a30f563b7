#include "detectors/fast3d/depth_scale.h"

#include <cmath>
#include <stdexcept>

#include <opencv2/core.hpp>

#include "models/model_library.h"
#include "models/primitives.h"
#include "models/procedural.h"
#include "scenes/scene.h"
#include "sim/renderer.h"

namespace testbed::fast3d {

namespace {

// A thin square plate facing +z with its front face at z = 0.
ModelLibrary PlateLibrary(double side_m) {
  const float s = static_cast<float>(side_m);
  Model m = BuiltinModel(1, "depth_scale_plate", "plate", MakeBox(Eigen::Vector3f(s, s, 0.004f)));
  for (auto& v : m.mesh.positions) v.z() -= 0.002f;
  m.info = ComputeModelInfo(m.mesh);
  ModelLibrary lib;
  lib.Add(std::move(m));
  return lib;
}

}  // namespace

DepthScaleFit CalibrateDepthScale(const SensorPreset& sensor, const CameraIntrinsics& intrinsics,
                                  const DepthScaleCalibrationOptions& o) {
  const ModelLibrary lib = PlateLibrary(o.plate_side_m);
  Scene scene;
  scene.name = "fast3d_depth_scale";
  ObjectInstance plate;
  plate.obj_id = 1;
  // Turned in its plane: the edges cross pixels at every sub-pixel phase, so the pixel
  // count estimates the area without the bias of edges aligned with the pixel grid.
  plate.world_from_obj.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  scene.instances = {plate};
  scene.support.enabled = false;
  for (std::size_t i = 0; i < o.depths_m.size(); ++i) {
    CameraSpec cam;
    cam.name = "cal" + std::to_string(i);
    cam.sensor = sensor.name;
    cam.intrinsics = intrinsics;
    cam.world_from_cam = LookAt(Eigen::Vector3d(0, 0, o.depths_m[i]), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
    scene.cameras.push_back(cam);
  }
  Renderer renderer(lib);
  renderer.SetScene(scene);
  const SensorSimulator sim(renderer, sensor);
  RenderOptions ro;
  ro.color = false;
  ro.depth = true;
  ro.ground_truth = false;
  ro.threads = 1;
  DepthScaleFit fit;
  for (std::size_t i = 0; i < scene.cameras.size(); ++i) {
    const cv::Mat depth = sim.Capture(scene.cameras[i], ro, o.seed, static_cast<int>(i)).frame.image.depth;
    const int pixels = cv::countNonZero(depth > 0);
    if (pixels < 16) continue;  // out of the sensor's range
    fit.depth_mm.push_back(1000.0 * o.depths_m[i]);
    fit.mm_per_pixel.push_back(1000.0 * o.plate_side_m / std::sqrt(static_cast<double>(pixels)));
  }
  const std::size_t n = fit.depth_mm.size();
  if (n < 2) throw std::runtime_error("CalibrateDepthScale: the plate is seen at fewer than two depths");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sx += fit.depth_mm[i];
    sy += fit.mm_per_pixel[i];
    sxx += fit.depth_mm[i] * fit.depth_mm[i];
    sxy += fit.depth_mm[i] * fit.mm_per_pixel[i];
  }
  const double dn = static_cast<double>(n);
  fit.function.a = (dn * sxy - sx * sy) / (dn * sxx - sx * sx);
  fit.function.b = (sy - fit.function.a * sx) / dn;
  double r2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = fit.mm_per_pixel[i] - fit.function.MmPerPixel(fit.depth_mm[i]);
    r2 += r * r;
  }
  fit.rms_mm_per_pixel = std::sqrt(r2 / dn);
  return fit;
}

}  // namespace testbed::fast3d
