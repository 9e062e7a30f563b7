#pragma once
// Paper 001's place localisation as a testbed detector, "fast3d": FAST+3D salient points,
// plane-rectified SIFT-histogram descriptors, FLANN best-bin-first matching, RANSAC and
// Horn's absolute orientation (features.h, place_matching.h, horn.h).
//
// Training renders its own rig, as the paper's training stage does: the corridor of the
// places preset named by `places_preset` (its posters are props, not targets, so the
// TrainingRenderer does not hold them), one reference view per place, frontal at
// `reference_distance_m` through the sensor `train_sensor`; each place's model is that
// view's features with their 3D points and the reference camera's pose. Detect localises
// the capture's first image against every place and returns at most one detection: the
// place with the most RANSAC inliers (>= min_inliers), obj_id = the place's poster prop
// (kFirstPosterPropId + place, scenes/props.h), cam_from_obj = the estimated
// cam_from_world (posters are modelled in the world frame), i.e. ref_from_query composed
// with the reference camera; score = inliers; box = the inliers' extent.
// `features: "sift"` is Table I's baseline (cv::SIFT detect + describe, same matching).
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& Fast3dParamSpecs();

struct Fast3dQueryStats {
  int scene_id = 0, im_id = 0;
  int fast_points = 0, salient_points = 0, descriptors = 0;
  int correspondences = 0, inliers = 0;  // of the best place
  int place = -1;                        // localised place, -1 none
  double time_features_s = 0, time_match_s = 0, time_total_s = 0;
};

class Fast3dDetector : public Detector {
 public:
  explicit Fast3dDetector(DetectorParams params);
  ~Fast3dDetector() override;
  std::string Name() const override { return "fast3d"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  // {"training": {...}, "query": {...means...}} numbers only.
  std::string StatisticsJson() const override;
  std::vector<Fast3dQueryStats> QueryStats() const;

  struct Impl;

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
