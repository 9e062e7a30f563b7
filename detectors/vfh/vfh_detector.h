#pragma once
// "vfh": paper 000's comparison (IV-D, Fig. 14): the Viewpoint Feature Histogram of Rusu
// et al. 2010 (PCL VFHEstimation, 308 bins) per training view's segmented cloud (views of
// each object around the viewing hemisphere, TrainingRenderer) and per scene cluster
// (foreground components of depth background subtraction against one empty frame of the
// scene, detectors/edgelets/depth_regions.h); each cluster takes the training view of the
// smallest histogram-intersection distance, and its pose is that view's pose moved so
// that the view's cloud centroid lands on the cluster's centroid (turned onto its ray).
// One detection per cluster; score = histogram intersection (1 = identical).
//
// Thread-safe and deterministic after Train. PCL stays inside detectors/vfh/*.cc.
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& VfhParamSpecs();

class VfhDetector : public Detector {
 public:
  explicit VfhDetector(DetectorParams params);
  ~VfhDetector() override;
  std::string Name() const override { return "vfh"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  BackgroundRequest Background() const override { return {1}; }
  void LearnBackground(int scene_id, const std::vector<Capture>& empty_frames) override;
  std::string StatisticsJson() const override;

  struct Impl;

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
