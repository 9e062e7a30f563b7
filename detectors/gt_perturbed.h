#pragma once
// gt-perturbed: the reference detector (reference, not a pipeline). It reports the true
// poses of the target objects of an image (from a GroundTruthOracle), perturbed by known
// amounts, so that a scoring run with a known answer calibrates the scores: zero noise
// must give AR 1.0; translation noise sigma per axis gives the recall that sigma implies.
//
// Per GT instance g of image (scene, im), every draw is a pure function of
// HashKey({seed, scene, im, g.gt_id, stream, k}):
//   - missed with probability miss_rate;
//   - cam_from_obj = (t + n_t, exp([n_r]) R) with n_t ~ N(0, trans_noise_m^2) per camera
//     axis and n_r a rotation vector ~ N(0, (rot_noise_deg in rad)^2) per axis;
//   - score = 0.5 + 0.5 visib_fract + N(0, score_noise^2);
//   - 2D box = bbox_visib (COCO extent w + 1, h + 1) shifted by the projected translation
//     noise; world position = world_from_cam * t.
// Plus per image floor(f) + Bernoulli(f - floor(f)) false positives (f =
// false_positives_per_image): a random object of the trained library (of the oracle
// before Train), random pose 0.5..1.5 m in
// front of the camera, score U(0, 0.5) + score noise, a random 40..120 px box.
// Instances with visib_fract < min_visib_fract or = 0 are not reported (nothing seen).
#include <memory>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& GtPerturbedParamSpecs();

class GtPerturbedDetector : public Detector {
 public:
  GtPerturbedDetector(DetectorParams params, std::shared_ptr<const GroundTruthOracle> oracle);
  std::string Name() const override { return "gt-perturbed"; }
  std::string Description() const override;
  bool IsReference() const override { return true; }
  const DetectorParams& Params() const override { return params_; }
  // Remembers the library's ids: false positives are drawn among them.
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;

 private:
  DetectorParams params_;
  std::shared_ptr<const GroundTruthOracle> oracle_;
  std::vector<int> object_ids_;
};

}  // namespace testbed
