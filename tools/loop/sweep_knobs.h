#pragma once
// The knobs of `testbed sweep` (tools/loop/sweep.h): the three documents a knob changes
// (the scene preset JSON, the sensor preset JSON, the detector's parameters), the valid
// keys of a set of documents, one knob applied to copies of them, and what a point's
// dataset measured.
//
//   SweepDocuments base = ...;                        // as read from their files
//   std::vector<std::string> keys = ValidKeys(base);  // sorted
//   SweepDocuments d = base;
//   ApplyKnob("scene.num_objects.max", 4, base, d);   // then ParsePreset(d.preset.dump(), ...)
//
// Keys (KEY) are named after the document they change, and applied to that document's
// JSON, which is then re-read by its own strict parser (so a bad value fails exactly as it
// would in a preset / sensor / params file, naming the field):
//   scene.PATH      a number in the scene preset JSON (scenes/generators.h), dotted, e.g.
//                   scene.min_gap, scene.camera.look_at_jitter, scene.lights.0.intensity.
//                   RANGE fields (num_objects, num_distractors, duplicates, visib_fract,
//                   yaw_deg, ambient, camera.distance, camera.elevation_deg,
//                   camera.azimuth_deg, lights.*) take scene.K = v (fixed: min = max = v),
//                   scene.K.min = v or scene.K.max = v (one end; the other stays as the
//                   preset has it, or its default).
//   sensor.PATH     a number in the sensor preset JSON, e.g.
//                   sensor.structured_light.baseline_m; plus sensor.noise_scale (multiplies
//                   every noise std the JSON gives: structured_light axial_a, axial_b,
//                   lateral_a, lateral_b, disparity_noise_px; stereo sigma_disparity_px; tof
//                   read_noise_electrons; color sigma) and sensor.resolution_scale (scales
//                   the sensor's intrinsics, or the preset camera's when the sensor has none:
//                   width, height rounded, f, and c as (c + 0.5) s - 0.5).
//   detector.KEY    a number / integer parameter of the detector (its ParamSpecs).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "detectors/detector.h"
#include "eval/sweep.h"

namespace testbed {

// The three documents a knob can change, and what they were read from.
struct SweepDocuments {
  nlohmann::json preset;
  std::string preset_source;
  nlohmann::json sensor;    // null when the run has no single sensor to vary
  std::string sensor_name;  // --sensor or the preset camera's
  nlohmann::json params;    // detector params object
  std::vector<ParamSpec> specs;
};

// Every valid key of the documents, sorted.
std::vector<std::string> ValidKeys(const SweepDocuments& d);

// Applies one knob to `d` (a copy of `base`; scale knobs read their base values there).
void ApplyKnob(const std::string& key, double v, const SweepDocuments& base, SweepDocuments& d);

// Scales an intrinsics object {width, height, fx, fy, cx, cy} by s (sensor.resolution_scale).
void ScaleIntrinsics(nlohmann::json& k, double s);

// Means of the scene statistics of a point's dataset (DATASET/test/*/scene_stats.json):
// scenes, objects / targets / distractors per scene, camera distance and elevation,
// clutter, visib_fract and target distance of the targets in view, occlusion targeting.
// {} without statistics.
nlohmann::json MeasuredStats(const std::filesystem::path& dataset);

// Per-scene (recalled, valid GTs) from SCORES.json breakdowns.knobs.scene.
std::vector<std::pair<double, double>> PerSceneRecall(const nlohmann::json& scores);


// The --vary axes, each key checked against `keys` (sorted). Throws std::invalid_argument
// "--vary KEY: not a knob of WHAT; valid keys: ..." (`what` names the preset, sensor and
// detector) or ParseVary's message.
std::vector<SweepAxis> ParseSweepAxes(const std::vector<std::string>& vary, const std::vector<std::string>& keys,
                                      const std::string& what);

// ParseBreakRule plus the check that the score is one of ObjectiveScoreKeys(). Throws
// std::invalid_argument "--break RULE: 'S' is not a score; scores: ...".
BreakRule ParseSweepBreakRule(const std::string& arg);

// Index of `break_axis` among the axes (0 when empty). Throws std::invalid_argument
// "--break-axis K: not one of the --vary keys".
int BreakAxisIndex(const std::vector<SweepAxis>& axes, const std::string& break_axis);

// "a, b, c".
std::string JoinList(const std::vector<std::string>& v, const char* sep = ", ");

// The text as JSON; throws std::runtime_error "WHERE: not valid JSON: ..." (the sweep's
// documents keep nlohmann's sorted key order in sweep_config.json).
nlohmann::json ParseSweepJson(const std::string& text, const std::string& where);

}  // namespace testbed
