#pragma once
// "local-shape": paper 002's recognition pipeline (local shape descriptors, 4.2) as a
// Detector.
//
// Train: per target model, the library mesh welded and subdivided to
// `model_resolution_m` (detectors/local_shape/surface.h), ~`model_seeds` voxel-grid
// seeds and their descriptors (param `descriptor`: si, 3dsc, fpfh, usc, shot, rops; PCL;
// support radius = the paper's multiplier x `resolution_m`).
// Detect: depth of image 0 -> cloud (sim/depth_cloud.h) -> scene mesh (2D Delaunay of
// the z-normalised points, stride 2 = 0.25 decimation, long edges removed, area-weighted
// normals) -> seeds at half the models' median voxel (the paper's doubled target
// resolution) -> descriptors -> FLANN randomized k-d trees (4 trees, 512 checks) with the
// nearest / second-nearest ratio -> per model: the top 10 % of correspondences, quality-
// weighted RANSAC on 3, 1 % inlier floor, 150 ICP iterations. One detection per accepted
// model, score = inlier correspondences, cam_from_obj in the camera of image 0.
// With `remove_detected` the models are tried in id order and each accepted object's
// scene seeds leave the scene before the next (the paper's second experiment).
//
// Thread-safe and deterministic after Train (RANSAC and FLANN seeded from seed, scene
// id, image id, object id). PCL and OpenCV stay in detectors/local_shape/*.cc.
//
//   auto d = MakeDetector("local-shape", R"({"descriptor": "shot"})");
//   d->Train(library, renderer);
//   Detections dets = d->Detect(capture);
#include <memory>
#include <string>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& LocalShapeParamSpecs();

class LocalShapeDetector : public Detector {
 public:
  explicit LocalShapeDetector(DetectorParams params);
  ~LocalShapeDetector() override;
  std::string Name() const override { return "local-shape"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  // {"train": {...}, "detect": {means of counts and stage times (keys ending _s)}}.
  std::string StatisticsJson() const override;

  struct Impl;
  const Impl& Internals() const { return *impl_; }  // for tests (pipeline.h types)

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
