// testbed sweep --preset P --detector D --vary KEY=a:b:step [--vary ...] --scenes N --seed K
// --out DIR: the closed loop of `bench` (tools/closed_loop.h) over a grid of knob values.
//
// Knobs (KEY) are named after the document they change, and applied to that document's
// JSON, which is then re-read by its own strict parser (so a bad value fails exactly as it
// would in a preset / sensor / params file, naming the field):
//   scene.PATH      a number in the scene preset JSON (scenes/generators.h), dotted, e.g.
//                   scene.min_gap, scene.camera.look_at_jitter, scene.lights.0.intensity.
//                   RANGE fields (num_objects, num_distractors, duplicates, visib_fract, yaw_deg, ambient,
//                   camera.distance, camera.elevation_deg, camera.azimuth_deg, lights.*) take
//                   scene.K = v (fixed: min = max = v), scene.K.min = v or scene.K.max = v
//                   (one end; the other stays as the preset has it, or its default).
//   sensor.PATH     a number in the sensor preset JSON (assets/sensors/NAME.json of --sensor,
//                   else of the preset's camera), e.g. sensor.structured_light.baseline_m;
//                   plus sensor.noise_scale (multiplies every noise std the JSON gives:
//                   structured_light axial_a, axial_b, lateral_a, lateral_b,
//                   disparity_noise_px; stereo sigma_disparity_px; tof read_noise_electrons;
//                   color sigma) and sensor.resolution_scale (scales the sensor's intrinsics,
//                   or the preset camera's when the sensor has none: width, height rounded,
//                   f, and c as (c + 0.5) s - 0.5).
//   detector.KEY    a number / integer parameter of the detector (its ParamSpecs).
// A bad KEY is rejected before any work with the list of valid keys (--list-keys prints
// it), and every grid point's documents are parsed before the first point runs.
// --params-from-study NAME takes the base parameters from the best set of a `testbed
// optimize` study (sweep.json "params_from_study" says which), so a sweep explores one
// knob around the optimum.
//
// Grid point p runs in DIR/points/PPPP/ exactly as `bench` would (dataset/, results.csv,
// SCORES.json, bench.json with kind "sweep" and the point's knobs), from the same per-scene
// seeds SceneSeed(K, i) at every point, with the sensor model applied (as `generate`),
// occlusion targeting when the preset asks for it, and scene statistics; then the point's
// row (point.json: knobs requested and measured, scores, per-scene bootstrap CI of recall,
// times) and a run in the experiment database. point.json is written last: a point with
// it is finished and kept on a rerun (resume); any other point folder is redone. --shard
// i/n runs the points with index % n == i; every process rewrites DIR/sweep.json from the
// finished points on disk, so the last shard to end (or any rerun) writes the full table.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "detectors/detector.h"
#include "eval/experiment_db.h"
#include "eval/report.h"
#include "eval/sweep.h"
#include "models/model_library.h"
#include "scenes/generators.h"
#include "sim/sensor.h"
#include "tools/cli_common.h"
#include "tools/closed_loop.h"
#include "tools/commands.h"
#include "tools/detect_common.h"
#include "tools/progress.h"
#include "tools/timing.h"

namespace testbed {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;


json ParseJsonText(const std::string& text, const std::string& where) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw std::runtime_error(where + ": not valid JSON: " + e.what());
  }
}

// Preset RANGE / INT_RANGE fields (scenes/generators.h) and the range an absent one has.
struct RangeField {
  const char* path;
  double def_min, def_max;  // NaN: the value being set (min = max = v)
};
const RangeField kRangeFields[] = {
    {"num_objects", NAN, NAN},          {"num_distractors", 0, 0},
    {"duplicates", 0, 0},
    {"visib_fract", 0, 1},              {"yaw_deg", 0, 360},
    {"ambient", 0.3, 0.3},              {"camera.distance", NAN, NAN},
    {"camera.elevation_deg", NAN, NAN}, {"camera.azimuth_deg", 0, 360},
    {"lights.count", 1, 2},             {"lights.elevation_deg", 35, 85},
    {"lights.azimuth_deg", 0, 360},     {"lights.intensity", 0.4, 0.8},
};
// Scalars a preset may leave out.
const char* const kSceneScalars[] = {"min_gap", "max_tries", "frames_per_scene", "visib_attempts",
                                     "camera.look_at_jitter"};
const char* const kNoiseFields[] = {"structured_light.axial_a", "structured_light.axial_b",
                                    "structured_light.lateral_a", "structured_light.lateral_b",
                                    "structured_light.disparity_noise_px", "stereo.sigma_disparity_px",
                                    "tof.read_noise_electrons", "color.sigma"};

json::json_pointer Pointer(const std::string& dotted) {
  std::string p;
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) p += "/" + part;
  return json::json_pointer(p);
}

json Number(double v) {
  if (std::floor(v) == v && std::fabs(v) < 1e15) return static_cast<long long>(v);
  return v;
}

// Dotted paths of the numbers in j (objects; arrays of objects by index; arrays of numbers
// such as colours and id lists are not knobs).
void NumericLeaves(const json& j, const std::string& prefix, std::vector<std::string>* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      NumericLeaves(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (j[i].is_object()) NumericLeaves(j[i], prefix + "." + std::to_string(i), out);
    }
  } else if (j.is_number()) {
    out->push_back(prefix);
  }
}

const RangeField* FindRange(const std::string& path) {
  for (const RangeField& r : kRangeFields) {
    if (path == r.path) return &r;
  }
  return nullptr;
}

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

// The three documents a knob can change, and what they were read from.
struct Documents {
  json preset;
  std::string preset_source;
  json sensor;              // null when the run has no single sensor to vary
  std::string sensor_name;  // --sensor or the preset camera's
  json params;              // detector params object
  std::vector<ParamSpec> specs;
};

std::vector<std::string> ValidKeys(const Documents& d) {
  std::set<std::string> keys;
  std::vector<std::string> leaves;
  NumericLeaves(d.preset, "", &leaves);
  for (const std::string& l : leaves) keys.insert("scene." + l);
  for (const RangeField& r : kRangeFields) {
    const std::string p = r.path;
    if (StartsWith(p, "lights.") && !(d.preset.contains("lights") && d.preset["lights"].is_object())) continue;
    keys.insert("scene." + p);
    keys.insert("scene." + p + ".min");
    keys.insert("scene." + p + ".max");
  }
  for (const char* s : kSceneScalars) keys.insert(std::string("scene.") + s);
  if (!d.sensor.is_null()) {
    leaves.clear();
    NumericLeaves(d.sensor, "", &leaves);
    for (const std::string& l : leaves) keys.insert("sensor." + l);
    keys.insert("sensor.resolution_scale");
    for (const char* f : kNoiseFields) {
      if (d.sensor.contains(Pointer(f))) keys.insert("sensor.noise_scale");
    }
  }
  for (const ParamSpec& s : d.specs) {
    if (s.type == ParamSpec::Type::kNumber || s.type == ParamSpec::Type::kInt) keys.insert("detector." + s.key);
  }
  return {keys.begin(), keys.end()};
}

std::string Join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

void ScaleIntrinsics(json& k, double s) {
  for (const char* f : {"width", "height"}) {
    if (k.contains(f) && k[f].is_number()) {
      k[f] = std::max<long long>(1, std::llround(k[f].get<double>() * s));
    }
  }
  for (const char* f : {"fx", "fy"}) {
    if (k.contains(f) && k[f].is_number()) k[f] = k[f].get<double>() * s;
  }
  for (const char* f : {"cx", "cy"}) {
    if (k.contains(f) && k[f].is_number()) k[f] = (k[f].get<double>() + 0.5) * s - 0.5;
  }
}

// Applies one knob to the documents (which are copies of the base ones).
void ApplyKnob(const std::string& key, double v, const Documents& base, Documents& d) {
  if (StartsWith(key, "scene.")) {
    std::string path = key.substr(6);
    std::string end;
    if (!FindRange(path)) {
      for (const char* e : {".min", ".max"}) {
        const std::string sfx = e;
        if (path.size() > sfx.size() && path.compare(path.size() - sfx.size(), sfx.size(), sfx) == 0 &&
            FindRange(path.substr(0, path.size() - sfx.size()))) {
          end = sfx.substr(1);
          path = path.substr(0, path.size() - sfx.size());
        }
      }
    }
    const RangeField* range = FindRange(path);
    const json::json_pointer ptr = Pointer(path);
    if (range && !end.empty()) {
      json r = json::object();
      if (d.preset.contains(ptr) && d.preset[ptr].is_object()) {
        r = d.preset[ptr];
      } else if (d.preset.contains(ptr) && d.preset[ptr].is_number()) {
        r = {{"min", d.preset[ptr]}, {"max", d.preset[ptr]}};
      } else {
        r = {{"min", std::isnan(range->def_min) ? Number(v) : Number(range->def_min)},
             {"max", std::isnan(range->def_max) ? Number(v) : Number(range->def_max)}};
      }
      r[end] = Number(v);
      d.preset[ptr] = r;
    } else {
      d.preset[ptr] = Number(v);
    }
  } else if (key == "sensor.noise_scale") {
    for (const char* f : kNoiseFields) {
      const json::json_pointer ptr = Pointer(f);
      if (base.sensor.contains(ptr) && base.sensor[ptr].is_number()) {
        d.sensor[ptr] = base.sensor[ptr].get<double>() * v;
      }
    }
  } else if (key == "sensor.resolution_scale") {
    if (d.sensor.contains("intrinsics") && d.sensor["intrinsics"].is_object()) {
      json k = base.sensor["intrinsics"];
      ScaleIntrinsics(k, v);
      d.sensor["intrinsics"] = k;
    } else {
      json k = base.preset.at("camera").at("intrinsics");
      ScaleIntrinsics(k, v);
      d.preset["camera"]["intrinsics"] = k;
    }
  } else if (StartsWith(key, "sensor.")) {
    d.sensor[Pointer(key.substr(7))] = Number(v);
  } else if (StartsWith(key, "detector.")) {
    const std::string k = key.substr(9);
    for (const ParamSpec& s : d.specs) {
      if (s.key == k) d.params[k] = s.type == ParamSpec::Type::kInt ? Number(std::round(v)) : json(v);
    }
  }
}

struct PointSetup {
  GridPoint point;
  std::string label;  // "KEY=V, KEY=V"
  ScenePreset preset;
  std::optional<SensorPreset> sensor;
  std::string sensor_json;  // when varied
  std::string params_text;
};

// Measured scene statistics of a point's dataset (scene_stats.json of every scene).
json MeasuredStats(const fs::path& dataset) {
  double scenes = 0, objects = 0, targets = 0, distractors = 0;
  double frames = 0, clutter_n = 0, clutter = 0, cam_d = 0, cam_e = 0, visib_n = 0, visib = 0, dist = 0;
  double targeting_n = 0, targeting_in = 0;
  const fs::path split = dataset / "test";
  if (!fs::is_directory(split)) return json::object();
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(split)) {
    if (e.is_directory() && fs::exists(e.path() / "scene_stats.json")) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& dir : dirs) {
    const json j = ParseJsonText(ReadTextFile(dir / "scene_stats.json"), (dir / "scene_stats.json").string());
    ++scenes;
    objects += j.value("objects", 0);
    targets += j.value("targets", 0);
    distractors += j.value("distractors", 0);
    if (j.contains("occlusion_targeting")) {
      ++targeting_n;
      targeting_in += j["occlusion_targeting"].value("in_range", false);
    }
    for (const json& f : j.value("frames", json::array())) {
      ++frames;
      if (f.contains("clutter")) {
        ++clutter_n;
        clutter += f["clutter"].get<double>();
      }
      cam_d += f.value("camera_distance", 0.0);
      cam_e += f.value("camera_elevation_deg", 0.0);
      for (const json& t : f.value("targets", json::array())) {
        if (!t.value("in_view", false)) continue;
        ++visib_n;
        visib += t.value("visib_fract", 0.0);
        dist += t.value("distance", 0.0);
      }
    }
  }
  json m = json::object();
  if (scenes == 0) return m;
  m["scenes"] = scenes;
  m["objects_mean"] = objects / scenes;
  m["targets_mean"] = targets / scenes;
  m["distractors_mean"] = distractors / scenes;
  if (frames > 0) {
    m["camera_distance_mean"] = cam_d / frames;
    m["camera_elevation_deg_mean"] = cam_e / frames;
  }
  if (clutter_n > 0) m["clutter_mean"] = clutter / clutter_n;
  if (visib_n > 0) {
    m["visib_fract_mean"] = visib / visib_n;
    m["target_distance_mean"] = dist / visib_n;
  }
  if (targeting_n > 0) m["occlusion_targeting_in_range"] = targeting_in / targeting_n;
  return m;
}

// Per-scene (recalled, valid GTs) from SCORES.json breakdowns.knobs.scene.
std::vector<std::pair<double, double>> PerSceneRecall(const json& scores) {
  std::vector<std::pair<double, double>> units;
  const json::json_pointer p("/breakdowns/knobs/scene");
  if (!scores.contains(p)) return units;
  for (const auto& [name, g] : scores[p].items()) {
    (void)name;
    units.push_back({g.value("correct", 0.0), g.value("gts", 0.0)});
  }
  return units;
}

const char* const kScoreNames[] = {
    "bop19_average_recall", "bop19_average_recall_vsd", "bop19_average_recall_mssd", "bop19_average_recall_mspd",
    "success_rate", "guess_score", "recognition_rate", "detection_rate", "precision", "recall", "fppi", "auc",
    "segmentation_accuracy", "classification_accuracy", "time_per_image_s"};

std::string PointName(int index) {
  char b[32];
  std::snprintf(b, sizeof(b), "%04d", index);
  return b;
}


}  // namespace

int RunSweep(int argc, char** argv) {
  CLI::App app{
      "Stress test: the closed loop of `testbed bench` over a grid of scene, sensor and detector "
      "knobs (--vary KEY=a:b:step or KEY=v1,v2,...; several make a grid). Every point uses the "
      "same per-scene seeds, so points differ only in the knobs. Writes DIR/points/PPPP/ (a bench "
      "run folder each, SCORES.json, point.json), DIR/sweep.json (the table, breaking points), "
      "DIR/report/index.html (score and time vs knob, per-scene bootstrap CI, breaking point) and "
      "one run per point in the experiment database. Resumable; --shard i/n splits the points. "
      "Keys: scene.PATH (preset JSON; RANGE fields as K, K.min, K.max), sensor.PATH (sensor "
      "preset JSON; plus sensor.noise_scale, sensor.resolution_scale), detector.KEY (parameters); "
      "--list-keys prints the valid ones.",
      "testbed sweep"};
  std::string preset_name, detector_name, out_dir, params_file, db_file, sensor_name, shard_arg, from_study;
  std::string break_arg = "recall<0.5", break_axis;
  std::vector<std::string> vary;
  int scenes = 1, threads = 0, max_points = 0, resamples = 1000;
  std::uint64_t seed = 0;
  bool no_report = false, no_vsd = false, list_keys = false;
  app.add_option("--preset", preset_name, "preset name (assets/scenes/NAME.json) or JSON file")->required();
  app.add_option("--detector", detector_name, "detector name (testbed detect --help lists them)")->required();
  app.add_option("--vary", vary, "KEY=a:b:step or KEY=v1,v2,... (repeat for a grid; first slowest)");
  app.add_option("--scenes", scenes, "scenes per grid point")->check(CLI::Range(1, 100000000));
  app.add_option("--seed", seed, "run seed; scene i uses SceneSeed(seed, i) at every point");
  app.add_option("--out", out_dir, "sweep folder");
  app.add_option("--params", params_file, "JSON file with the detector's base parameters");
  app.add_option("--params-from-study", from_study,
                 "base parameters: the best set of this `testbed optimize` study (its database: --db, else "
                 "DIR/../experiments.sqlite, else env TESTBED_DB / ./experiments.sqlite)");
  app.add_option("--sensor", sensor_name, "sensor model for every camera (name or file); the base of sensor.* knobs");
  app.add_option("--break", break_arg, "breaking point rule SCORE<LEVEL (or <=, >, >=)")->capture_default_str();
  app.add_option("--break-axis", break_axis, "knob along which the breaking point is sought (default: first --vary)");
  app.add_option("--shard", shard_arg, "i/n: only grid points with index % n == i");
  app.add_option("--max-points", max_points, "stop after this many new points (0: all); a rerun goes on")
      ->check(CLI::Range(0, 100000000));
  app.add_option("--bootstrap", resamples, "bootstrap resamples of the per-scene CI")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--db", db_file, "experiment database (default DIR/../experiments.sqlite)");
  app.add_flag("--no-report", no_report, "skip the HTML report");
  app.add_flag("--no-vsd", no_vsd, "skip VSD in the scores");
  app.add_flag("--list-keys", list_keys, "print the valid --vary keys of the preset / sensor / detector and exit");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  const double t_start = NowMs();

  // ------------------------------------------------------------ validate before any work
  const DetectorInfo& info = FindDetector(detector_name);
  std::string params_text = ReadParamsFile(params_file);
  json params_origin;  // sweep.json "params_from_study" when the base is a study's best set
  if (!from_study.empty()) {
    // The study's best set as the base: the sweep explores knobs around the optimum.
    if (!params_file.empty()) throw std::invalid_argument("--params-from-study: give it or --params, not both");
    std::vector<fs::path> candidates;
    if (!db_file.empty()) {
      candidates.push_back(db_file);
    } else {
      if (!out_dir.empty()) {
        fs::path d = fs::absolute(out_dir).lexically_normal();
        if (!d.has_filename()) d = d.parent_path();
        candidates.push_back(d.parent_path() / "experiments.sqlite");
      }
      candidates.push_back(DefaultExperimentDbPath());
    }
    std::optional<Study> study;
    fs::path study_db;
    for (const fs::path& c : candidates) {
      if (!fs::is_regular_file(c)) continue;
      ExperimentDbOptions o;
      o.create = false;
      if ((study = ExperimentDb::Open(c, o).FindStudy(from_study))) {
        study_db = c;
        break;
      }
    }
    if (!study) {
      std::string where;
      for (const fs::path& c : candidates) where += (where.empty() ? "" : ", ") + c.string();
      throw std::invalid_argument("--params-from-study " + from_study + ": no such study in " + where +
                                  " (pass --db)");
    }
    if (study->detector != detector_name) {
      throw std::invalid_argument("--params-from-study " + from_study + ": the study is of detector '" +
                                  study->detector + "', not --detector " + detector_name);
    }
    ExperimentDbOptions o;
    o.create = false;
    const std::optional<ParamSet> best = ExperimentDb::Open(study_db, o).BestParamSet(from_study);
    if (!best) {
      throw std::invalid_argument("--params-from-study " + from_study + ": no set of the study is done yet (" +
                                  study_db.string() + ")");
    }
    params_text = best->params_json;
    params_origin = {{"study", from_study}, {"db", study_db.string()}, {"param_set", best->id},
                     {"objective", study->objective}, {"value", *best->objective}};
    std::fprintf(stderr, "base parameters: study %s, best set %lld (%s %.4f): %s\n", from_study.c_str(),
                 static_cast<long long>(best->id), study->objective.c_str(), *best->objective,
                 best->params_json.c_str());
  }
  ParseDetectorParams(detector_name, params_text);
  const ScenePreset base_preset = FindPreset(preset_name);
  Documents base;
  base.preset_source = base_preset.source;
  base.preset = ParseJsonText(ReadTextFile(base_preset.source), base_preset.source);
  base.params = ParseJsonText(params_text.empty() ? "{}" : params_text,
                              !from_study.empty() ? "--params-from-study " + from_study
                                                  : (params_file.empty() ? "--params" : params_file));
  base.specs = info.params;
  const bool rig = !base_preset.camera.rig_sensors.empty();
  if (rig && !sensor_name.empty()) {
    throw std::invalid_argument("--sensor: preset " + base_preset.name +
                                " has a multi-sensor rig (camera.rig_sensors); each rig sensor names its own");
  }
  if (!rig) {
    base.sensor_name = sensor_name.empty() ? base_preset.camera.sensor : sensor_name;
    SensorPreset sp;
    try {
      sp = LoadSensorPreset(base.sensor_name);
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(std::string(sensor_name.empty() ? "preset camera sensor: " : "--sensor: ") +
                                  e.what());
    }
    base.sensor = sp.source.empty() ? json{{"name", sp.name}, {"type", "ideal"}}
                                    : ParseJsonText(ReadTextFile(sp.source), sp.source);
  }
  const std::vector<std::string> keys = ValidKeys(base);
  if (list_keys) {
    for (const std::string& k : keys) std::printf("%s\n", k.c_str());
    return 0;
  }
  if (out_dir.empty()) throw std::invalid_argument("--out is required (see --help)");
  if (vary.empty()) throw std::invalid_argument("--vary is required (see --help; --list-keys lists the keys)");
  std::vector<SweepAxis> axes;
  for (const std::string& v : vary) {
    SweepAxis a = ParseVary(v);
    if (!std::binary_search(keys.begin(), keys.end(), a.key)) {
      throw std::invalid_argument("--vary " + a.key + ": not a knob of preset " + base_preset.name +
                                  (rig ? "" : ", sensor " + base.sensor_name) + " and detector " + detector_name +
                                  "; valid keys: " + Join(keys));
    }
    axes.push_back(a);
  }
  const std::vector<GridPoint> grid = ExpandGrid(axes);
  const BreakRule rule = ParseBreakRule(break_arg);
  if (std::none_of(std::begin(kScoreNames), std::end(kScoreNames), [&](const char* s) { return rule.score == s; })) {
    std::vector<std::string> names(std::begin(kScoreNames), std::end(kScoreNames));
    throw std::invalid_argument("--break " + rule.text + ": '" + rule.score + "' is not a score; scores: " + Join(names));
  }
  int break_index = 0;
  if (!break_axis.empty()) {
    break_index = -1;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      if (axes[k].key == break_axis) break_index = static_cast<int>(k);
    }
    if (break_index < 0) throw std::invalid_argument("--break-axis " + break_axis + ": not one of the --vary keys");
  }
  const Shard shard = ParseShard(shard_arg);
  bool sensor_varied = !sensor_name.empty();
  for (const SweepAxis& a : axes) sensor_varied |= StartsWith(a.key, "sensor.");

  // Every point's documents, parsed by their own strict parsers.
  std::vector<PointSetup> setups;
  for (const GridPoint& p : grid) {
    PointSetup s;
    s.point = p;
    Documents d = base;
    std::vector<std::string> parts;
    for (std::size_t k = 0; k < axes.size(); ++k) {
      ApplyKnob(axes[k].key, p.values[k], base, d);
      parts.push_back(axes[k].key + "=" + KnobValueText(p.values[k]));
    }
    s.label = Join(parts);
    const std::string where = "grid point " + std::to_string(p.index) + " (" + s.label + ")";
    try {
      s.preset = ParsePreset(d.preset.dump(), base.preset_source);
      if (sensor_varied) {
        s.sensor_json = d.sensor.dump();
        s.sensor = ParseSensorPreset(s.sensor_json, base.sensor_name);
      }
      s.params_text = d.params.dump();
      ParseDetectorParams(detector_name, s.params_text);
    } catch (const std::exception& e) {
      throw std::invalid_argument(where + ": " + e.what());
    }
    setups.push_back(std::move(s));
  }

  // The sweep's identity: a folder holds one sweep (points of another would not compare).
  const fs::path dir = out_dir;
  fs::create_directories(dir / "points");
  json config = {{"preset", base_preset.name},
                 {"preset_json", base.preset},
                 {"detector", detector_name},
                 {"params", base.params},
                 {"sensor", rig ? json(nullptr) : json(base.sensor_name)},
                 {"sensor_override", !sensor_name.empty()},
                 {"seed", seed},
                 {"scenes", scenes},
                 {"vsd", !no_vsd},
                 {"axes", json::array()}};
  for (const SweepAxis& a : axes) config["axes"].push_back({{"key", a.key}, {"values", a.values}});
  const fs::path config_file = dir / "sweep_config.json";
  if (fs::exists(config_file)) {
    const json old = ParseJsonText(ReadTextFile(config_file), config_file.string());
    if (old != config) {
      throw std::invalid_argument(config_file.string() +
                                  ": this folder holds a different sweep (preset, detector, params, sensor, seed, "
                                  "scenes or --vary differ); use another --out");
    }
  } else {
    WriteJsonAtomic(config_file, config);
  }
  std::filesystem::path dir_abs = fs::absolute(dir).lexically_normal();
  if (!dir_abs.has_filename()) dir_abs = dir_abs.parent_path();
  const fs::path db = db_file.empty() ? dir_abs.parent_path() / "experiments.sqlite" : fs::path(db_file);
  if (info.kind == DetectorInfo::Kind::kReference) {
    std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n", detector_name.c_str(),
                 kReferenceNote);
  }

  // ------------------------------------------------------------ the points
  std::vector<const PointSetup*> todo;
  int kept = 0;
  for (const PointSetup& s : setups) {
    if (s.point.index % shard.count != shard.index) continue;
    const fs::path pdir = dir / "points" / PointName(s.point.index);
    if (fs::exists(pdir / "point.json")) {
      ++kept;
      continue;
    }
    if (max_points > 0 && static_cast<int>(todo.size()) >= max_points) continue;
    todo.push_back(&s);
  }
  double t_work = 0;  // generating (incl. render, write, stats), training, detecting, scoring
  double t_gen = 0, t_detect = 0, t_score = 0, t_db = 0, t_rows = 0, t_call = 0;
  std::unique_ptr<ExperimentDb> database;
  const double t_lib0 = NowMs();
  const ModelLibrary library = ModelLibrary::Default();  // loading models: part of generating
  const double t_lib = NowMs() - t_lib0;
  t_gen += t_lib;
  t_work += t_lib;
  Progress bar("sweep", static_cast<long>(todo.size()) * scenes);
  for (const PointSetup* s : todo) {
    const fs::path pdir = dir / "points" / PointName(s->point.index);
    if (fs::exists(pdir)) fs::remove_all(pdir);  // interrupted before: redo
    ClosedLoopOptions loop;
    loop.preset = s->preset;
    loop.detector = detector_name;
    loop.params_text = s->params_text;
    loop.scenes = scenes;
    loop.seed = seed;
    loop.threads = threads;
    loop.compute_vsd = !no_vsd;
    loop.sensor = s->sensor;
    loop.kind = "sweep";
    json knobs = json::object();
    for (std::size_t k = 0; k < axes.size(); ++k) knobs[axes[k].key] = s->point.values[k];
    loop.bench_extra = {{"sweep", {{"point", s->point.index}, {"knobs", knobs}, {"label", s->label},
                                   {"sweep_dir", dir_abs.string()}}}};
    if (!s->sensor_json.empty()) loop.bench_extra["sweep"]["sensor_json"] = json::parse(s->sensor_json);
    loop.progress = &bar;
    loop.library = &library;
    const double t_call0 = NowMs();
    const ClosedLoopResult r = RunClosedLoop(loop, pdir);
    t_call += NowMs() - t_call0;
    const double t_rest0 = NowMs();
    const double work = r.t_setup + r.t_write_results + r.t_gen + r.t_render + r.t_write + r.t_stats + r.t_train + r.t_detect + r.t_score;
    t_work += work;
    t_gen += r.t_setup + r.t_write_results + r.t_gen + r.t_render + r.t_write + r.t_stats;
    t_detect += r.t_train + r.t_detect;
    t_score += r.t_score;

    // The point's row.
    json row = {{"point", s->point.index}, {"dir", "points/" + PointName(s->point.index)}, {"label", s->label},
                {"knobs", knobs}};
    const json measured = MeasuredStats(pdir / "dataset");
    row["measured"] = measured;
    json measured_knobs = json::object();
    for (const SweepAxis& a : axes) {
      const std::string stat = MeasuredStatOfKnob(a.key);
      if (!stat.empty() && measured.contains(stat)) measured_knobs[a.key] = {{"stat", stat}, {"value", measured[stat]}};
    }
    row["measured_knobs"] = measured_knobs;
    json scores = json::object();
    for (auto it = r.scores.begin(); it != r.scores.end(); ++it) {
      if (it.value().is_number()) scores[it.key()] = it.value();
    }
    row["scores"] = scores;
    BootstrapOptions bo;
    bo.resamples = resamples;
    bo.seed = seed ^ 0x5EEDB007ull;
    const Interval ci = BootstrapRatioCi(PerSceneRecall(r.scores), bo);
    row["ci"] = {{"recall", {{"lo", ci.lo}, {"hi", ci.hi}, {"scenes", ci.units}, {"confidence", bo.confidence},
                             {"resamples", bo.resamples}}}};
    row["time_s"] = r.bench.at("time_s");
    row["stopped_at_budget"] = r.bench.value("stopped_at_budget", false);
    const double t_db0 = NowMs();
    // The point's run, from what the loop has in memory (RecordRun on the folder gives the
    // same record, reading the dataset back).
    if (!database) database = std::make_unique<ExperimentDb>(ExperimentDb::Open(db));
    RunRecord rec;
    rec.kind = RunKind::kSweep;
    rec.preset = r.bench.value("preset", "");
    rec.detector = detector_name;
    rec.seed = static_cast<std::int64_t>(seed);
    rec.scenes = scenes;
    rec.images = r.measures.images;
    rec.params_json = r.bench.at("params").dump();
    rec.run_dir = fs::absolute(pdir).lexically_normal().string();
    rec.note = r.bench.value("note", "");
    rec.scores_json = r.scores.dump();
    rec.bench_json = r.bench.dump();
    rec.images_results = r.image_results;
    const std::int64_t run_id = database->AddRun(rec);
    t_db += NowMs() - t_db0;
    row["run_id"] = run_id;
    WriteJsonAtomic(pdir / "point.json", row);  // last: the point is finished
    t_rows += NowMs() - t_rest0;
  }
  bar.Done();

  // ------------------------------------------------------------ the table (all shards)
  const double t_table0 = NowMs();
  json points = json::array();
  for (const PointSetup& s : setups) {
    const fs::path f = dir / "points" / PointName(s.point.index) / "point.json";
    if (fs::exists(f)) points.push_back(ParseJsonText(ReadTextFile(f), f.string()));
  }
  const bool complete = points.size() == setups.size();
  // Breaking points: one curve along the break axis per combination of the other axes.
  json breaks = json::array();
  {
    std::map<std::vector<double>, std::vector<const json*>> curves;  // other axes' values -> rows
    for (const json& row : points) {
      std::vector<double> other;
      for (std::size_t k = 0; k < axes.size(); ++k) {
        if (static_cast<int>(k) != break_index) other.push_back(row["knobs"][axes[k].key].get<double>());
      }
      curves[other].push_back(&row);
    }
    for (const auto& [other, rows] : curves) {
      std::vector<double> x;
      std::vector<std::optional<double>> y;
      json at = json::object();
      std::size_t o = 0;
      for (std::size_t k = 0; k < axes.size(); ++k) {
        if (static_cast<int>(k) != break_index) at[axes[k].key] = other[o++];
      }
      for (const json* row : rows) {
        x.push_back((*row)["knobs"][axes[break_index].key].get<double>());
        const json& sc = (*row)["scores"];
        y.push_back(sc.contains(rule.score) ? std::optional<double>(sc[rule.score].get<double>()) : std::nullopt);
      }
      const BreakingPoint bp = FindBreakingPoint(x, y, rule);
      json b = {{"rule", rule.text}, {"axis", axes[break_index].key}, {"at", at}, {"found", bp.found},
                {"points", rows.size()},
                {"curve_complete", rows.size() == axes[break_index].values.size()}};
      if (bp.found) {
        b["knob"] = bp.knob;
        b["first_broken_point"] = (*rows[bp.first_broken])["point"];
        b["at_first_point"] = bp.at_first_point;
        b["interpolated"] = bp.interpolated;
      }
      if (std::none_of(y.begin(), y.end(), [](const auto& v) { return v.has_value(); })) {
        b["note"] = "score " + rule.score + " is absent from every point's SCORES.json (it does not apply)";
      }
      breaks.push_back(b);
    }
  }
  json sweep = {{"kind", "sweep"},
                {"preset", base_preset.name},
                {"detector", detector_name},
                {"detector_description", info.description},
                {"reference", info.kind == DetectorInfo::Kind::kReference},
                {"params", base.params},
                {"sensor", config["sensor"]},
                {"seed", seed},
                {"scenes", scenes},
                {"axes", config["axes"]},
                {"break", {{"rule", rule.text}, {"score", rule.score}, {"level", rule.level},
                           {"axis", axes[break_index].key},
                           {"semantics", "first grid point (in --vary order) whose score meets the rule; the knob "
                                         "value is interpolated linearly between it and the previous point, or "
                                         "is the first point's value when that one already breaks"}}},
                {"breaking_points", breaks},
                {"points_total", setups.size()},
                {"points_done", points.size()},
                {"complete", complete},
                {"points", points}};
  if (info.kind == DetectorInfo::Kind::kReference) sweep["note"] = std::string("gt-perturbed: ") + kReferenceNote;
  if (!params_origin.is_null()) sweep["params_from_study"] = params_origin;

  // Timing of this invocation: overhead = wall - (generate + train + detect + score).
  const double t_table = NowMs() - t_table0;
  double t_report = 0;
  auto timing = [&](double wall_ms) {
    const double overhead = std::max(0.0, wall_ms - t_work);
    return json{{"points_run", todo.size()}, {"points_kept", kept}, {"wall", wall_ms / 1000},
                {"generate_render_write_stats", t_gen / 1000}, {"train_detect", t_detect / 1000},
                {"score", t_score / 1000}, {"overhead", overhead / 1000},
                {"overhead_fraction", wall_ms > 0 ? overhead / wall_ms : 0},
                {"overhead_parts", {{"closed_loop_other", (t_call - (t_work - t_lib)) / 1000},
                                    {"point_rows_and_database", t_rows / 1000}, {"database", t_db / 1000},
                                    {"table", t_table / 1000}, {"report", t_report / 1000}}}};
  };
  sweep["timing"] = timing(NowMs() - t_start);
  WriteJsonAtomic(dir / "sweep.json", sweep);
  if (!no_report) {
    const double t0 = NowMs();
    const ReportSummary rs = WriteReport(dir);
    t_report = NowMs() - t0;
    std::printf("report: %s\n", rs.index_html.c_str());
  }
  const double wall_ms = NowMs() - t_start;
  sweep["timing"] = timing(wall_ms);
  WriteJsonAtomic(dir / "sweep.json", sweep);

  // ------------------------------------------------------------ summary
  std::printf("%s%s: %s on %s, %zu grid points (%zu run now, %d kept%s), %d scenes each\n", dir.c_str(),
              info.kind == DetectorInfo::Kind::kReference ? " [reference, not a pipeline]" : "",
              detector_name.c_str(), base_preset.name.c_str(), setups.size(), todo.size(), kept,
              complete ? "" : (", " + std::to_string(setups.size() - points.size()) + " to do").c_str(), scenes);
  for (const json& row : points) {
    const json& sc = row["scores"];
    std::printf("  %s  %s: %s %s", row["dir"].get<std::string>().c_str(), row["label"].get<std::string>().c_str(),
                rule.score.c_str(), sc.contains(rule.score) ? std::to_string(sc[rule.score].get<double>()).c_str() : "-");
    if (rule.score == "recall") {
      std::printf(" [%.3f, %.3f]", row["ci"]["recall"]["lo"].get<double>(), row["ci"]["recall"]["hi"].get<double>());
    }
    for (const auto& [k, m] : row["measured_knobs"].items()) {
      std::printf(" | measured %s %.4g", m["stat"].get<std::string>().c_str(), m["value"].get<double>());
    }
    std::printf("\n");
  }
  for (const json& b : breaks) {
    std::string at;
    for (const auto& [k, v] : b["at"].items()) at += " at " + k + "=" + KnobValueText(v.get<double>());
    if (b["found"].get<bool>()) {
      std::printf("breaking point (%s)%s: %s = %.6g%s\n", rule.text.c_str(), at.c_str(),
                  b["axis"].get<std::string>().c_str(), b["knob"].get<double>(),
                  b["at_first_point"].get<bool>() ? " (already at the first point)" : "");
    } else {
      std::printf("breaking point (%s)%s: not reached over %s\n", rule.text.c_str(), at.c_str(),
                  b["axis"].get<std::string>().c_str());
    }
  }
  const json& t = sweep["timing"];
  if (todo.empty()) {
    std::printf("timing: wall %.2f s, no grid point run now (every one of this shard was finished)\n",
                t["wall"].get<double>());
  } else {
    std::printf("timing: wall %.2f s = generate/render/write/stats %.2f s + train/detect %.2f s + score %.2f s + "
                "sweep overhead %.3f s (%.2f %% of wall)\n",
                t["wall"].get<double>(), t["generate_render_write_stats"].get<double>(),
                t["train_detect"].get<double>(), t["score"].get<double>(), t["overhead"].get<double>(),
                100 * t["overhead_fraction"].get<double>());
  }
  std::printf("experiment database %s; table %s\n", db.c_str(), (dir / "sweep.json").c_str());
  return 0;
}

}  // namespace testbed
