#include "detectors/capture.h"

#include <stdexcept>

namespace testbed {
namespace {
SensorImage DeepCopy(const SensorImage& in) {
  SensorImage out;
  out.camera = in.camera;
  out.intrinsics = in.intrinsics;
  out.world_from_cam = in.world_from_cam;
  out.timestamp_s = in.timestamp_s;
  out.color = in.color.clone();
  out.depth = in.depth.clone();
  return out;
}
}  // namespace

Capture Capture::FromSensorImages(int scene_id, int im_id, const std::vector<SensorImage>& images) {
  if (images.empty()) throw std::invalid_argument("Capture: needs at least one sensor image");
  Capture c;
  c.scene_id_ = scene_id;
  c.im_id_ = im_id;
  c.images_.reserve(images.size());
  for (const SensorImage& im : images) c.images_.push_back(DeepCopy(im));
  return c;
}

Capture Capture::FromBop(const BopReader& reader, const BopScene& scene, int im_id) {
  auto it = scene.images.find(im_id);
  if (it == scene.images.end()) {
    throw std::invalid_argument(scene.dir.string() + ": no image " + std::to_string(im_id));
  }
  const BopImage& bi = it->second;
  SensorImage im;
  im.camera = scene.split;
  const BopCamera cam = reader.Camera();
  im.intrinsics = cam.intrinsics;
  im.intrinsics.fx = bi.K(0, 0);
  im.intrinsics.fy = bi.K(1, 1);
  im.intrinsics.cx = bi.K(0, 2);
  im.intrinsics.cy = bi.K(1, 2);
  if (bi.has_world_from_cam) im.world_from_cam = bi.world_from_cam;
  im.depth = reader.LoadDepth(scene, im_id);
  try {
    im.color = reader.LoadRgb(scene, im_id);
  } catch (const std::exception&) {
    im.color = cv::Mat();  // depth-only datasets
  }
  if (!im.depth.empty()) {
    im.intrinsics.width = im.depth.cols;
    im.intrinsics.height = im.depth.rows;
  }
  Capture c;
  c.scene_id_ = scene.scene_id;
  c.im_id_ = im_id;
  c.images_.push_back(std::move(im));
  return c;
}

}  // namespace testbed
