#pragma once
// A sweep: the closed loop of `bench` (tools/loop/closed_loop.h) over a grid of knob values
// (tools/loop/sweep_knobs.h), the library behind `testbed sweep`.
//
//   SweepOptions o;
//   o.preset = "tiny_test"; o.detector = "gt-perturbed"; o.out = "sw";
//   o.vary = {"scene.num_objects=1:3:1"};
//   SweepBase base = LoadSweepBase(o);          // documents, valid keys (--list-keys)
//   SweepResult r = RunKnobSweep(o, base);      // r.sweep is DIR/sweep.json
//
// A bad key is rejected before any work with the list of valid keys, and every grid
// point's documents are parsed before the first point runs. `params_from_study` takes the
// base parameters from the best set of a `testbed optimize` study (sweep.json
// "params_from_study" says which), so a sweep explores one knob around the optimum.
//
// Grid point p runs in DIR/points/PPPP/ exactly as `bench` would (dataset/, results.csv,
// SCORES.json, bench.json with kind "sweep" and the point's knobs), from the same per-scene
// seeds SceneSeed(K, i) at every point, with the sensor model applied (as `generate`),
// occlusion targeting when the preset asks for it, and scene statistics; then the point's
// row (point.json: knobs requested and measured, scores, per-scene bootstrap CI of recall,
// times) and a run in the experiment database. point.json is written last: a point with
// it is finished and kept on a rerun (resume); any other point folder is redone. A shard
// runs the points with index % n == i; every process rewrites DIR/sweep.json from the
// finished points on disk, so the last shard to end (or any rerun) writes the full table.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "detectors/detector.h"
#include "eval/sweep.h"
#include "scenes/generators.h"
#include "tools/loop/sweep_knobs.h"

namespace testbed {

struct SweepOptions {
  std::string preset, detector;  // names (or files)
  std::vector<std::string> vary;  // KEY=a:b:step or KEY=v1,v2,... (first slowest)
  int scenes = 1;
  std::uint64_t seed = 0;
  std::filesystem::path out;
  std::filesystem::path params_file;  // base parameters; "" = defaults
  std::string params_from_study;      // base parameters: this study's best set
  std::string sensor;                 // for every camera; the base of sensor.* knobs
  std::string break_rule = "recall<0.5";
  std::string break_axis;             // "" = the first axis
  std::string shard;                  // "i/n"; "" = all points
  int max_points = 0;                 // new points this call (0: all)
  int bootstrap_resamples = 1000;
  std::filesystem::path db;           // "" = DIR/../experiments.sqlite
  bool report = true;
  bool vsd = true;
  int threads = 0;
};

// What the sweep starts from: the base documents and their valid keys.
struct SweepBase {
  const DetectorInfo* info = nullptr;
  std::string params_text;
  nlohmann::json params_origin;  // sweep.json "params_from_study" (null without a study)
  ScenePreset preset;
  SweepDocuments docs;
  bool rig = false;  // a multi-sensor rig: no single sensor to vary
  std::vector<std::string> keys;  // ValidKeys(docs)
};

// Reads and validates the base: detector, parameters (or the study's best set), preset
// and sensor documents. Throws std::invalid_argument naming the flag.
SweepBase LoadSweepBase(const SweepOptions& options);

struct SweepResult {
  nlohmann::json sweep;  // as written to DIR/sweep.json
  std::filesystem::path dir, db, report_html;  // report_html empty without a report
  BreakRule rule;
  int points_total = 0, points_run = 0, points_kept = 0;
};

// Checks the grid (out, vary, break rule and axis, shard), parses every point's
// documents, runs the points of this shard that are not finished and writes the table.
// Throws std::invalid_argument before any work on bad options; then what the loop throws.
SweepResult RunKnobSweep(const SweepOptions& options, const SweepBase& base);

}  // namespace testbed
