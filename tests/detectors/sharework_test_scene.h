#pragma once
// Test fixtures of the sharework tests: boxes on the shop-floor table seen by the four
// corner cameras (ideal depth), rendered into one Capture with one image per camera.
#include <Eigen/Geometry>
#include <vector>

#include "detectors/capture.h"
#include "models/model_library.h"
#include "models/primitives.h"
#include "models/procedural.h"
#include "scenes/scene.h"
#include "sim/renderer.h"

namespace testbed::sharework_test {

// A box resting on z = 0, centred in x and y.
inline Model BoxModel(int id, const Eigen::Vector3f& size, const Eigen::Vector3f& color = {0.8f, 0.15f, 0.1f}) {
  Mesh mesh = MakeBox(size);
  for (auto& p : mesh.positions) p.z() += 0.5f * size.z();
  SetSingleColor(&mesh, color);
  Model m = BuiltinModel(id, "box" + std::to_string(id), "test", std::move(mesh));
  m.info = ComputeModelInfo(m.mesh);
  return m;
}

inline ObjectInstance At(int obj_id, double x, double y, double yaw_deg = 0) {
  ObjectInstance in;
  in.obj_id = obj_id;
  in.world_from_obj.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  in.world_from_obj.translation() = Eigen::Vector3d(x, y, 0);
  return in;
}

// The shop-floor table (1.6 x 0.8 m, beech colour) with four corner cameras of an 8 x 5 m
// floor 1.8 m above the table top, looking at its centre.
inline Scene ShopScene(const std::vector<ObjectInstance>& instances, int width = 552, double f = 302) {
  Scene s;
  s.name = "sharework_test";
  s.instances = instances;
  s.support.enabled = true;
  s.support.size_x = 1.6;
  s.support.size_y = 0.8;
  s.support.texture = "plain";
  s.support.color = {0.62f, 0.46f, 0.30f};
  s.background = {0.5f, 0.5f, 0.5f};
  s.ambient = 0.35;
  const double sx[4] = {1, -1, -1, 1}, sy[4] = {1, 1, -1, -1};
  for (int k = 0; k < 4; ++k) {
    CameraSpec cam;
    cam.name = "cam" + std::to_string(k);
    cam.intrinsics.width = width;
    cam.intrinsics.height = static_cast<int>(width * 1242 / 2208);
    cam.intrinsics.fx = cam.intrinsics.fy = f;
    cam.intrinsics.cx = 0.5 * cam.intrinsics.width - 0.5;
    cam.intrinsics.cy = 0.5 * cam.intrinsics.height - 0.5;
    cam.max_depth_m = 20;
    cam.world_from_cam = LookAt(Eigen::Vector3d(4 * sx[k], 2.5 * sy[k], 1.8), Eigen::Vector3d::Zero());
    s.cameras.push_back(cam);
  }
  return s;
}

inline std::vector<Frame> RenderFrames(const ModelLibrary& lib, const Scene& scene) {
  Renderer r(lib);
  r.SetScene(scene);
  RenderOptions ro;
  ro.threads = 2;
  std::vector<Frame> frames;
  for (const CameraSpec& cam : scene.cameras) frames.push_back(r.Render(cam, ro));
  return frames;
}

inline Capture RenderCapture(const ModelLibrary& lib, const Scene& scene, int scene_id = 0, int im_id = 0) {
  std::vector<SensorImage> images;
  for (const Frame& f : RenderFrames(lib, scene)) images.push_back(f.image);
  return Capture::FromSensorImages(scene_id, im_id, images);
}

}  // namespace testbed::sharework_test
