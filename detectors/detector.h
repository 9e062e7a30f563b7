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
// Pipelines that learn the empty scene (papers 000 and 004: a depth background, a
// mixture of Gaussians over ~1000 empty frames) declare it with Background(); whoever
// runs the detector renders that many captures of the scene's rig without the objects
// (detectors/background.h) and calls LearnBackground(scene_id, frames) once per scene,
// before that scene's first Detect. A pipeline that follows objects over time says
// Sequential(): it then gets a scene's captures one at a time, in time order (their
// SensorImage::timestamp_s), never concurrently (DetectAll in run_detector.h).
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

// What a detector wants to see of each scene before its objects arrive.
struct BackgroundRequest {
  int frames = 0;  // empty captures per scene (0: none, LearnBackground is not called)
  // True: the frames come one at a time (LearnBackground is called `frames` times per
  // scene, each with one capture, in frame order), so ~1000 large frames need not fit in
  // memory at once (paper 004); the detector finishes its model before the first Detect.
  bool streamed = false;
  // Relative std of the hall's lighting per frame (0: steady light): every light and the
  // ambient term of frame f scaled by max(0, 1 + flicker_std N(0, 1)), keyed per frame
  // (paper 004's flicker filter learns which pixels such changes flip).
  double flicker_std = 0;
  // True: the detector learns from the frames' colour only (frames after the first come
  // without depth), so the loop renders the still empty scene once per camera and derives
  // every frame from that render: the clean colour times the frame's flicker gain through
  // the sensor's colour model with the frame's own noise; frame 0 keeps its depth (a
  // camera recording a still hall: only the light and the colour noise change). Cost:
  // one render per camera plus `frames` colour-model passes (detectors/background.h).
  bool colour_only = false;
};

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
  // The empty-scene captures wanted per scene (default: none).
  virtual BackgroundRequest Background() const { return {}; }
  // Called once per scene (after Train, before the scene's first Detect, never
  // concurrently with Detect) with Background().frames captures of the scene's rig
  // without objects: same cameras, independent sensor noise per frame, no ground truth.
  virtual void LearnBackground(int scene_id, const std::vector<Capture>& empty_frames) {}
  // True: the captures of a scene come one at a time in time order (timestamps), so the
  // detector may carry state from one frame to the next. False (default): any order, on
  // several threads.
  virtual bool Sequential() const { return false; }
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
