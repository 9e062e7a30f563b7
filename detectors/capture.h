#pragma once
// Capture: what a detector is given for one detection call. One or more sensor images
// (colour, depth, intrinsics, world_from_cam extrinsics, timestamps) plus the BOP scene
// and image ids that name the capture in results files.
//
// By construction a Capture carries no ground truth: its only members are copies of
// SensorImage (sim/frame.h: "everything a real sensor would deliver") and two integers.
// It has no FrameGroundTruth / InstanceGt / Scene member, and it can be built only
//   - from SensorImage values (e.g. frame.image of a rendered Frame), or
//   - from one image of a BOP dataset on disk (rgb + depth + K + world_from_cam only;
//     scene_gt / scene_gt_info / masks are never read).
// There is deliberately no constructor from Frame, FrameGroundTruth or Scene (the tests
// static_assert this), so code that hands a detector a Capture cannot leak ground truth
// through it. The one detector allowed to see ground truth (the gt-perturbed reference)
// receives it through its own constructor, never through a Capture.
//
//   Capture c = Capture::FromSensorImages(scene_id, im_id, {frame.image});
//   Capture d = Capture::FromBop(reader, bop_scene, im_id);
//   Detections dets = detector.Detect(c);
#include <vector>

#include "sim/bop_dataset.h"
#include "sim/frame.h"

namespace testbed {

class Capture {
 public:
  // Deep-copies the images (cv::Mat pixels are cloned, so later edits of the source
  // frames do not reach the capture). Throws std::invalid_argument on an empty list.
  static Capture FromSensorImages(int scene_id, int im_id, const std::vector<SensorImage>& images);
  static Capture FromSensorImage(int scene_id, int im_id, const SensorImage& image) {
    return FromSensorImages(scene_id, im_id, {image});
  }
  // Image `im_id` of a BOP scene: rgb (if present), depth in metres, K, world_from_cam
  // (identity when the dataset has none), camera name = the split name. Reads no GT file.
  static Capture FromBop(const BopReader& reader, const BopScene& scene, int im_id);

  int SceneId() const { return scene_id_; }
  int ImId() const { return im_id_; }
  const std::vector<SensorImage>& Images() const { return images_; }
  const SensorImage& Image(std::size_t k = 0) const { return images_.at(k); }
  std::size_t NumImages() const { return images_.size(); }

 private:
  Capture() = default;
  int scene_id_ = 0;
  int im_id_ = 0;
  std::vector<SensorImage> images_;
};

}  // namespace testbed
