#pragma once
// Paper 001 IV's object detectors as one implementation with three modes, registered as
// "rfch", "rococo" and "rococo3d":
//   rfch      receptive-field co-occurrence histograms (cooccurrence.h): per object the
//             window with the highest histogram intersection (>= ch_threshold);
//   rococo    + the Haar-wavelet texture check (texture_shape.h) on the best windows;
//   rococo3d  + 3D shape words: the window's phrase must intersect the object's phrase
//             by >= phrase_threshold; score = co-occurrence x phrase intersection.
// Windows are the reference view's object box scaled by the depth-scale function (the
// depth at the window centre against the reference depth), on a grid over the half-size
// image. Training: turntable views of each target (TrainingRenderer), k-means clusters
// per object, one reference histogram / texture / phrase per view; the shape vocabulary
// is k-means over the words of every object's views. Detections: obj_id, score, 2D box
// (BOP 2D), world position of the box centre's depth point; overlapping detections of
// different objects keep the higher score (one label per region).
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& RococoParamSpecs();

class RococoDetector : public Detector {
 public:
  enum class Mode { kRfch, kRococo, kRococo3d };
  RococoDetector(Mode mode, DetectorParams params);
  ~RococoDetector() override;
  std::string Name() const override;
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  std::string StatisticsJson() const override;

  struct Impl;

 private:
  Mode mode_;  // the registered mode, or the `stages` parameter's
  std::string registered_name_;
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
