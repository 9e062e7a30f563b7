#pragma once
// The Detector interface and the registry of detectors by name.
//
// A detector learns from the simulator (Train: views of each model that the
// TrainingRenderer renders for it) and then looks at Captures (Detect). A Capture holds
// only what sensors deliver (capture.h), so a pipeline cannot see ground truth. After
// Train, Detect must be thread-safe (commands call it for several captures at once) and
// its output a pure function of (trained state, capture): results do not depend on the
// thread count.
//
// Parameters are a JSON object validated when the detector is made (detector_params.h):
// unknown keys, wrong types and out-of-range values throw std::invalid_argument naming
// the detector, the key and the constraint.
//
// Three kinds of registered detectors:
//   kPipeline   MakeDetector(name, params)           a real pipeline (captures only)
//   kReference  MakeReferenceDetector(name, params, oracle)
//               sees ground truth through an explicit GroundTruthOracle; it calibrates
//               the scoring and is labelled "reference, not a pipeline" everywhere
//   kExternal   not a per-capture Detector: a program run once over a BOP dataset on
//               disk (external.h, RunExternalDetector)
//
//   std::unique_ptr<Detector> d = MakeDetector("null", "{}");
//   d->Train(library, training_renderer);
//   Detections dets = d->Detect(capture);
#include <memory>
#include <string>
#include <vector>

#include "detectors/capture.h"
#include "detectors/detection.h"
#include "detectors/detector_params.h"
#include "detectors/gt_oracle.h"
#include "detectors/training_renderer.h"
#include "models/model_library.h"

namespace testbed {

inline constexpr const char* kReferenceNote = "reference, not a pipeline";

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::string Name() const = 0;         // the registry name
  virtual std::string Description() const = 0;  // one line; references say kReferenceNote
  virtual bool IsReference() const { return false; }
  virtual const DetectorParams& Params() const = 0;
  // Learn the models; may render views and use a cache (TrainingRenderer::CachePath).
  virtual void Train(const ModelLibrary& library, const TrainingRenderer& renderer) = 0;
  // Thread-safe after Train. "Nothing found" is an empty list.
  virtual Detections Detect(const Capture& capture) const = 0;
  // What the pipeline measured about itself over the Train and Detect calls so far (e.g.
  // paper 003's features per view, correspondences, inliers, stage times): a JSON object
  // of numbers (nested objects allowed), or "" when the detector records nothing. The
  // closed loop writes it into SCORES.json as "detector_stats", so the experiment
  // database keeps it per run (scores "detector_stats.KEY").
  virtual std::string StatisticsJson() const { return ""; }
};

struct DetectorInfo {
  enum class Kind { kPipeline, kReference, kExternal };
  std::string name;
  std::string description;
  Kind kind = Kind::kPipeline;
  std::vector<ParamSpec> params;
};

// Every registered detector, sorted by name.
std::vector<DetectorInfo> RegisteredDetectors();
// Throws std::invalid_argument "unknown detector 'X' (available: ...)".
const DetectorInfo& FindDetector(const std::string& name);
// Validates `params_json` (empty = defaults) against the detector's specs.
DetectorParams ParseDetectorParams(const std::string& name, const std::string& params_json);

// A pipeline detector. Throws std::invalid_argument on an unknown name, bad params, or
// a name of another kind (a reference needs an oracle; external runs on datasets).
std::unique_ptr<Detector> MakeDetector(const std::string& name, const std::string& params_json);
// A reference detector with its ground truth.
std::unique_ptr<Detector> MakeReferenceDetector(const std::string& name,
                                                const std::string& params_json,
                                                std::shared_ptr<const GroundTruthOracle> oracle);

}  // namespace testbed
