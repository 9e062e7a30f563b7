#pragma once
// "local-shape": paper 002's recognition pipeline (local shape descriptors, 4.2) as a
// Detector.
//
// Train: per target model, the library mesh welded and subdivided to
// `model_resolution_m` (detectors/local_shape/surface.h), ~`model_seeds` voxel-grid
// seeds and their descriptors (param `descriptor`: si, 3dsc, fpfh, usc, shot, rops; PCL;
// support radius = the paper's multiplier x `resolution_m`). With `cache` (default) each
// model's seeds and descriptors are stored under TrainingRenderer::CacheRoot()/local_shape/
// ModelCacheKey (pipeline.h: the model's geometry, the descriptor and the model-side
// parameters, the renderer's intrinsics), so the arms and experiments that share them
// describe each model once.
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
#include <set>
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
  // Detect with only the models whose obj_id is in `obj_ids` searched (nullptr: all, as
  // Detect). A model's pose does not depend on which other models are searched (its
  // RANSAC seed is keyed by its id), except through `remove_detected`.
  Detections DetectModels(const Capture& capture, const std::set<int>* obj_ids) const;
  // {"train": {...}, "detect": {means of counts and stage times (keys ending _s)}}.
  std::string StatisticsJson() const override;

  struct Impl;
  const Impl& Internals() const { return *impl_; }  // for tests (pipeline.h types)

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

// "local-shape-targets": local-shape as paper 002's recognition experiments run it (4.2, 5:
// each view's annotated objects are the query models, as BOP19's test targets), a
// REFERENCE: per capture it reads from the GroundTruthOracle WHICH objects the view
// holds (never their poses) and searches only those models (DetectModels). Same
// parameters and statistics as local-shape; with remove_detected the view's objects are
// tried in id order and each detected one's scene seeds removed before the next (the
// paper's second experiment).
class LocalShapeTargetsDetector : public Detector {
 public:
  LocalShapeTargetsDetector(DetectorParams params, std::shared_ptr<const GroundTruthOracle> oracle);
  ~LocalShapeTargetsDetector() override;
  std::string Name() const override { return "local-shape-targets"; }
  std::string Description() const override;
  bool IsReference() const override { return true; }
  const DetectorParams& Params() const override { return learner_.Params(); }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  std::string StatisticsJson() const override { return learner_.StatisticsJson(); }

 private:
  LocalShapeDetector learner_;
  std::shared_ptr<const GroundTruthOracle> oracle_;
};

// "local-shape-matching": paper 002's feature-matching benchmark (4.1) over a closed loop,
// a REFERENCE (it reads ground truth through a GroundTruthOracle): Train as local-shape;
// per capture, the scene mesh of image 0, and per target instance of the image the
// model's seeds matched exactly (L2, nearest / second-nearest ratio) against the target
// seeds at the GT-moved seed positions (local_shape/matching_benchmark.h). It detects
// nothing; StatisticsJson pools the ranked matches over every view (in scene / image /
// gt order, so the figures do not depend on the thread count) into the paper's PRC:
// {"matching": {"auc", "precision_top_1pct", "precision", "recall", "matches", "possible",
//   "mean_occlusion", "mean_clutter", "prc": {"recall_at_1mp_NNN": recall where
//   1 - precision <= NNN / 100}, "groups": {GROUP: the same per geometric group}}}.
class LocalShapeMatchingBenchmark : public Detector {
 public:
  LocalShapeMatchingBenchmark(DetectorParams params, std::shared_ptr<const GroundTruthOracle> oracle);
  ~LocalShapeMatchingBenchmark() override;
  std::string Name() const override { return "local-shape-matching"; }
  std::string Description() const override;
  bool IsReference() const override { return true; }
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  std::string StatisticsJson() const override;

 private:
  struct State;
  DetectorParams params_;
  std::shared_ptr<const GroundTruthOracle> oracle_;
  std::unique_ptr<LocalShapeDetector> learner_;  // Train and the options
  std::unique_ptr<State> state_;
};

}  // namespace testbed
