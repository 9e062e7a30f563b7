#pragma once
// The closed loop of `testbed bench`, shared with `testbed sweep`: generate N scenes of a
// preset (scene i from SceneSeed(seed, i)), render each frame once, write it to
// RUN/dataset (BOP), hand the detector captures without ground truth, score its results,
// and write RUN/results.csv (+ results.json with 2D boxes), RUN/SCORES.json and
// RUN/bench.json. Recording in the experiment database and the report are the caller's.
//
//   ClosedLoopOptions o;
//   o.preset = FindPreset("tabletop_basic");
//   o.detector = "gt-perturbed";
//   o.scenes = 10;
//   ClosedLoopResult r = RunClosedLoop(o, "out/run");
//
// Every scene goes through the step `generate` runs (GenerateAndCaptureScene,
// tools/loop/scene_capture.h), so a bench or sweep dataset equals a generate dataset of
// the same preset, seed and sensor: frames go through SensorSimulator (each camera's
// sensor model, or `sensor` for all), the preset's visib_fract is honoured
// (sim/occlusion_targeting.h), the preset's props (scenes/props.h) are in the scenes and
// in models/ but never trained on, a moving scene is rendered at each camera's time step,
// every scene folder gets scene.json and scene_stats.json (plus the knob "scene" =
// "%06d" so the scores break down per scene), and the targets file counts target
// instances only (not distractors).
// Detectors are trained on the preset's "objects" only: its "distractors" are objects the
// detector does not know (and props are never trained on).
// The detector's parameters must have been validated (ParseDetectorParams) by the caller.
// Passes (closed_loop.cc): models, dataset (reused or written), detector trained,
// background captures (the place for detectors that learn the empty scene), scenes
// generated and detected, results files, scores, bench.json.
// Unlike `generate --sensor`, a `sensor` override keeps each camera's sensor name in
// scene.json (only the sensor model is replaced); a multi-sensor rig is written as one
// split "test" (camera k = image k).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detectors/detector.h"
#include "eval/bop_scoring.h"
#include "eval/experiment_db.h"
#include "eval/measures.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/sensor.h"
#include "tools/progress.h"

namespace testbed {

struct ClosedLoopOptions {
  ScenePreset preset;
  std::string detector;           // registry name
  std::string params_text = "{}";  // JSON object text of the detector's parameters
  int scenes = 1;
  std::uint64_t seed = 0;
  int threads = 0;
  bool compute_vsd = true;
  std::optional<SensorPreset> sensor;  // replaces every camera's sensor model when given
  std::string kind = "bench";      // bench.json "kind"
  nlohmann::json bench_extra = nlohmann::json::object();  // merged into bench.json
  Progress* progress = nullptr;    // ticked once per scene; null: an own "bench" bar
  // The model library to take the preset's models from; null: ModelLibrary::Default()
  // (loaded per call: a sweep passes one it loaded once).
  const ModelLibrary* library = nullptr;
  // A BOP dataset written before (by `generate`, or the dataset/ of an earlier bench run
  // of the same preset): when set, nothing is generated or rendered; the detector runs
  // on every image of its split "test" and is scored against it, RUN/dataset is not
  // written and bench.json "dataset" names this folder. `scenes` must not exceed the
  // dataset's complete scenes (0: all of them). The images are already sensed: `sensor`,
  // when set, names the model they were sensed with (the dataset's scene.json keeps each
  // camera's own sensor name under an override), and is used only where the run renders
  // anew: the background captures of a detector that asks for them and the sensor told to
  // a RunSensorAware detector. A fixed validation set evaluated under many parameter sets
  // (`testbed optimize`, `testbed experiment`) is generated once this way.
  std::filesystem::path reuse_dataset;
  // A pipeline of the caller's own (C++ code linked against the testbed, tests) instead
  // of a registry entry: when set, `detector` is only its label and `params_text` must be
  // "{}" (the detector owns its parameters); it is trained, fed and scored exactly as a
  // registered pipeline.
  std::function<std::unique_ptr<Detector>()> make_detector;
};

struct ClosedLoopResult {
  Bop19Scores bop;
  MeasureScores measures;
  nlohmann::json scores;  // as written to SCORES.json
  nlohmann::json bench;   // as written to bench.json
  bool reference = false;
  // Milliseconds.
  // t_setup: the model library, the dataset's camera and models files, detector and
  // renderers made (before the loop; training is t_train). t_write_results: results.csv
  // and results.json (not in bench.json's write, which bench never counted).
  double t_setup = 0, t_gen = 0, t_render = 0, t_write = 0, t_stats = 0, t_train = 0, t_detect = 0, t_score = 0;
  double t_write_results = 0;
  double wall_s = 0;
  std::vector<std::string> warnings;
  // Per image in (scene, im) order, as RecordRun would read them back from the folder.
  std::vector<ImageResultRow> image_results;
};

// Throws what the generator, renderer, detector and scoring throw.
ClosedLoopResult RunClosedLoop(const ClosedLoopOptions& options, const std::filesystem::path& run_dir);

}  // namespace testbed
