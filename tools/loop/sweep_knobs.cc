// The knobs of a sweep (see sweep_knobs.h).
#include "tools/loop/sweep_knobs.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "tools/loop/files.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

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

}  // namespace

json ParseSweepJson(const std::string& text, const std::string& where) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw std::runtime_error(where + ": not valid JSON: " + e.what());
  }
}

std::vector<std::string> ValidKeys(const SweepDocuments& d) {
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

std::string JoinList(const std::vector<std::string>& v, const char* sep) {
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

void ApplyKnob(const std::string& key, double v, const SweepDocuments& base, SweepDocuments& d) {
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
    const json j = ParseSweepJson(ReadTextFile(dir / "scene_stats.json"), (dir / "scene_stats.json").string());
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


std::vector<SweepAxis> ParseSweepAxes(const std::vector<std::string>& vary, const std::vector<std::string>& keys,
                                      const std::string& what) {
  std::vector<SweepAxis> axes;
  for (const std::string& v : vary) {
    SweepAxis a = ParseVary(v);
    if (!std::binary_search(keys.begin(), keys.end(), a.key)) {
      throw std::invalid_argument("--vary " + a.key + ": not a knob of " + what + "; valid keys: " + JoinList(keys));
    }
    axes.push_back(a);
  }
  return axes;
}

BreakRule ParseSweepBreakRule(const std::string& arg) {
  const BreakRule rule = ParseBreakRule(arg);
  const std::vector<std::string> names = ObjectiveScoreKeys();
  if (std::find(names.begin(), names.end(), rule.score) == names.end()) {
    throw std::invalid_argument("--break " + rule.text + ": '" + rule.score + "' is not a score; scores: " +
                                JoinList(names));
  }
  return rule;
}

int BreakAxisIndex(const std::vector<SweepAxis>& axes, const std::string& break_axis) {
  if (break_axis.empty()) return 0;
  for (std::size_t k = 0; k < axes.size(); ++k) {
    if (axes[k].key == break_axis) return static_cast<int>(k);
  }
  throw std::invalid_argument("--break-axis " + break_axis + ": not one of the --vary keys");
}

}  // namespace testbed
