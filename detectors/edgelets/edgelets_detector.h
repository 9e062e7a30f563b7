#pragma once
// "edgelets": paper 000 (Damen, Gee, Calway, Mayol-Cuevas 2012), edgelet constellations
// over fixed paths for texture-minimal objects, as a Detector.
//
// Train: views of each object coarsely sampled around the viewing hemisphere
// (TrainingRenderer::ViewSphere, param `views`), edgelets from OpenCV's line segment
// detector (at most 10 px), 100 random paths ranked by the constellations they find, one
// quantised hash library per chosen path (detectors/edgelets/model.h, library.h).
// Detect: edgelets of the capture's image 0, the anytime search of search.h within
// `time_budget_ms` (wall clock, or with `budget_clock` = "work" a deterministic count of
// work units, `work_units_per_ms` of them per millisecond), box from the view's outline
// mapped by the refined affine map, score 1 - E / alpha, and a 6D pose from the scene's
// depth (placement.h). With `background_subtraction` the detector asks for one empty
// frame per scene (Background()) and searches only inside the foreground regions of the
// depth difference (depth_regions.h).
//
// Thread-safe and deterministic after Train (pair order seeded from seed, scene id and
// image id; with budget_clock "work" or time_budget_ms 0 the output does not depend on the
// machine's speed). OpenCV stays inside detectors/edgelets/*.cc.
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"

namespace testbed {

const std::vector<ParamSpec>& EdgeletsParamSpecs();

class EdgeletsDetector : public Detector {
 public:
  explicit EdgeletsDetector(DetectorParams params);
  ~EdgeletsDetector() override;
  std::string Name() const override { return "edgelets"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  BackgroundRequest Background() const override;
  void LearnBackground(int scene_id, const std::vector<Capture>& empty_frames) override;
  std::string StatisticsJson() const override;

  struct Impl;
  const Impl& Internals() const { return *impl_; }

 private:
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
