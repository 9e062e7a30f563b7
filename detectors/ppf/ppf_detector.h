#pragma once
// The point-pair-feature baselines as Detectors (issue 16).
//
// "ppf": own Drost et al. 2010 voting with Vidal et al. 2018's improvements
// (detectors/ppf/ppf_model.h): per target model a PPF table from normal-aware samples of
// the library mesh, cached under CacheRoot()/ppf/SHA-1(mesh, training parameters).
// Detect: depth of image 0 -> organised cloud with normals (sim/depth_cloud.h), pixel
// stride, support plane dropped (world z < table_margin_m) -> per model normal-aware
// sampling at the model's step -> voting, clustering -> view-dependent re-scoring of the
// best clusters -> OpenCV ICP (cv::ppf_match_3d::ICP, point-to-plane, the camera-facing
// model half, 3 levels) -> re-score; up to `top_n` separated poses per object with score
// >= score_threshold. Score = (depth inliers - free-space violations) / facing points.
//
// "ppf_opencv": OpenCV's cv::ppf_match_3d::PPF3DDetector, mended as issue 16 describes:
// the model is pre-sampled on a grid of 5 % of its box diagonal before trainModel (the
// raw dense samples do not finish), pose clustering gets relative thresholds
// (setSearchParams: 0.1 x diameter, the angle step; its defaults are absolute / always
// true), its averaged unnormalised quaternions are re-orthonormalised, ICP uses the
// camera-facing half and 3 levels; the same re-scoring and threshold as "ppf".
//
// Both: thread-safe and deterministic Detect; OpenCV and Eigen internals stay in the .cc.
//
//   auto d = MakeDetector("ppf", "{}");
//   d->Train(library, renderer);
//   Detections dets = d->Detect(capture);
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& PpfParamSpecs();
const std::vector<ParamSpec>& PpfOpencvParamSpecs();

class PpfDetector : public Detector {
 public:
  // `opencv`: the "ppf_opencv" variant (OpenCV's PPF3DDetector for the voting).
  PpfDetector(DetectorParams params, bool opencv);
  ~PpfDetector() override;
  std::string Name() const override;
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  // {"train": {models, model points, pairs, cache hits, time_train_s},
  //  "detect": {calls, means of counts, ICP residual and stage times (keys ending _s)}}.
  std::string StatisticsJson() const override;

  struct TrainInfo {
    int models = 0, loaded_from_cache = 0;
    double model_points = 0, pairs = 0, time_train_s = 0;
    std::vector<std::string> cache_files;
  };
  TrainInfo LastTrain() const;

  struct Impl;

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
