#pragma once
// "linemod": OpenCV's LINEMOD (cv::linemod, rgbd contrib; Hinterstoisser et al.) as a
// Detector, one of the field's baselines (issue 16).
//
// Train: per target model `views` TrainingRenderer views on the upper view sphere at
// `view_distance_m`; each view's colour (ColorGradient) and depth in mm (DepthNormal)
// with the model's mask become one template (addTemplate), remembered with its training
// cam_from_obj, its box and its masked depth. Templates and poses are cached under
// CacheRoot()/linemod/SHA-1(meshes, renderer, parameters) (cv::FileStorage).
// Detect: linemod::Detector::match on image 0 (padded to a multiple of the pyramid's
// spacing), per object the best `matches_per_object` matches; pose = the template's
// rotation turned onto the match's viewing ray, translation from the template's origin
// pixel offset and the median depth difference over its mask; then the depth baselines'
// verification (detectors/ppf/ppf_verify.h: view-dependent re-scoring, OpenCV ICP on the
// depth, threshold, separated top-n). Score as for ppf.
//
// What is mended around OpenCV's LINEMOD: depth must be CV_16U millimetres; match
// asserts image sizes divisible by T at every level (padded here); addTemplate returns -1
// for views with too few features (skipped and counted: views_rejected); match returns
// only a box corner and a template id (the pose is rebuilt here).
//
//   auto d = MakeDetector("linemod", R"({"views": 162})");
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& LinemodParamSpecs();

class LinemodDetector : public Detector {
 public:
  explicit LinemodDetector(DetectorParams params);
  ~LinemodDetector() override;
  std::string Name() const override { return "linemod"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  // {"train": {templates, views_rejected, loaded_from_cache, time_train_s},
  //  "detect": {calls, mean matches, ICP runs and residual, stage times (keys ending _s)}}.
  std::string StatisticsJson() const override;

  struct Impl;

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
