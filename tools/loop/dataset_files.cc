// Dataset root files shared by generate, merge and the closed loop (see dataset_files.h).
#include "tools/loop/dataset_files.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>

#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "tools/loop/files.h"

namespace testbed {
namespace {

nlohmann::json RangeJson(const Range& r) { return {{"min", r.min}, {"max", r.max}}; }
nlohmann::json RangeJson(const IntRange& r) { return {{"min", r.min}, {"max", r.max}}; }

struct Summary {
  double n = 0, sum = 0, min = 0, max = 0;
  std::vector<double> values;
  void Add(double v) {
    min = n == 0 ? v : std::min(min, v);
    max = n == 0 ? v : std::max(max, v);
    ++n;
    sum += v;
    values.push_back(v);
  }
  nlohmann::json Json() const {
    if (n == 0) return nullptr;
    std::vector<double> v = values;
    std::sort(v.begin(), v.end());
    return {{"count", values.size()}, {"mean", sum / n}, {"min", min}, {"max", max},
            {"median", v[v.size() / 2]}};
  }
};

// The statistics of one split over every complete scene on disk (stats.json minus knobs).
nlohmann::json SplitStats(const std::filesystem::path& root, const std::string& split) {
  BopReader reader(root);
  int scenes = 0, images = 0, without_stats = 0;
  std::map<int, int> objects_hist;
  std::vector<int> visib_hist(10, 0);
  Summary clutter, target_distance, camera_distance, camera_elevation, visib, targets_per_image;
  int out_of_view = 0, targeting_in_range = 0, targeting_scenes = 0;
  for (int scene_id : reader.Scenes(split)) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", scene_id);
    const std::filesystem::path file = root / split / name / "scene_stats.json";
    if (!std::filesystem::exists(file)) {
      ++without_stats;
      continue;
    }
    std::ifstream in(file);
    const nlohmann::json j = nlohmann::json::parse(in);
    ++scenes;
    ++objects_hist[j.at("objects").get<int>()];
    if (j.contains("occlusion_targeting")) {
      ++targeting_scenes;
      targeting_in_range += j["occlusion_targeting"].at("in_range").get<bool>();
    }
    for (const auto& f : j.at("frames")) {
      ++images;
      if (f.contains("clutter")) clutter.Add(f["clutter"].get<double>());
      camera_distance.Add(f.at("camera_distance").get<double>());
      camera_elevation.Add(f.at("camera_elevation_deg").get<double>());
      targets_per_image.Add(static_cast<double>(f.at("targets").size()));
      for (const auto& t : f.at("targets")) {
        if (!t.at("in_view").get<bool>()) {
          ++out_of_view;
          continue;
        }
        const double v = t.at("visib_fract").get<double>();
        visib.Add(v);
        ++visib_hist[std::min(9, static_cast<int>(v * 10))];
        target_distance.Add(t.at("distance").get<double>());
      }
    }
  }
  nlohmann::json hist = nlohmann::json::object();
  for (const auto& [n, c] : objects_hist) hist[std::to_string(n)] = c;
  nlohmann::json j = {
      {"scenes", scenes},
      {"images", images},
      {"scenes_without_stats", without_stats},
      {"objects_per_scene_histogram", hist},
      {"targets_per_image", targets_per_image.Json()},
      {"targets_out_of_view", out_of_view},
      {"visib_fract", visib.Json()},
      {"visib_fract_histogram", {{"bins", {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}},
                                 {"counts", visib_hist}}},
      {"clutter", clutter.Json()},
      {"target_distance", target_distance.Json()},
      {"camera_distance", camera_distance.Json()},
      {"camera_elevation_deg", camera_elevation.Json()}};
  if (targeting_scenes > 0) {
    j["occlusion_targeting"] = {{"scenes", targeting_scenes}, {"scenes_in_range", targeting_in_range}};
  }
  return j;
}

}  // namespace

std::uintmax_t FolderBytes(const std::filesystem::path& dir) {
  std::uintmax_t bytes = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) bytes += e.file_size();
  return bytes;
}

nlohmann::json PresetKnobsJson(const ScenePreset& p) {
  nlohmann::json k = {
      {"preset", p.name},
      {"generator", p.generator},
      {"objects", p.objects},
      {"num_objects", RangeJson(p.num_objects)},
      {"duplicates", RangeJson(p.duplicates)},
      {"distractors", p.distractors},
      {"num_distractors", RangeJson(p.num_distractors)},
      {"placement", p.drop ? "drop" : "upright"},
      {"bin", p.physics.bin},
      {"support_texture", p.support.texture},
      {"support_textures", p.support_textures},
      {"placement_area", {p.placement_size_x, p.placement_size_y}},
      {"ambient", RangeJson(p.ambient)},
      {"random_lights", p.random_lights},
      {"rig", p.rig.name},
      {"camera_distance", RangeJson(p.camera.view.distance)},
      {"camera_elevation_deg", RangeJson(p.camera.view.elevation_deg)},
      {"sensor", p.camera.sensor},
      {"frames_per_scene", p.frames_per_scene}};
  if (!p.camera.rig_sensors.empty()) {
    nlohmann::json rs = nlohmann::json::array();
    for (const RigSensorPreset& r : p.camera.rig_sensors) {
      rs.push_back({{"name", r.name}, {"sensor", r.sensor}});
    }
    k["rig_sensors"] = rs;
  }
  if (p.random_lights) {
    k["lights"] = {{"count", RangeJson(p.light_randomization.count)},
                   {"elevation_deg", RangeJson(p.light_randomization.elevation_deg)},
                   {"intensity", RangeJson(p.light_randomization.intensity)}};
  } else {
    k["lights"] = {{"count", p.lights.size()}};
  }
  if (p.target_visib) k["visib_fract"] = RangeJson(p.visib_fract);
  return k;
}

void WriteDatasetStats(const std::filesystem::path& root, const std::vector<std::string>& splits,
                       const nlohmann::json& knobs) {
  nlohmann::json j;
  if (splits.size() == 1) {
    j = SplitStats(root, splits[0]);
  } else {
    j["splits"] = nlohmann::json::object();
    for (const std::string& split : splits) j["splits"][split] = SplitStats(root, split);
  }
  j["knobs"] = knobs;
  WriteJsonAtomic(root / "stats.json", j);
}

std::string TargetsFileName(const std::string& split) {
  if (split.rfind("test_", 0) == 0 && split.size() > 5) {
    return "test_targets_bop19_" + split.substr(5) + ".json";
  }
  return "test_targets_bop19.json";
}

void WriteAllTargets(const BopWriter& writer, const std::string& split) {
  BopReader reader(writer.Root());
  std::vector<BopTarget> targets;
  for (int scene_id : reader.Scenes(split)) {
    const BopScene s = reader.LoadScene(split, scene_id);
    std::vector<bool> is_target;
    if (std::filesystem::exists(s.dir / "scene.json")) {
      const Scene scene = LoadScene(s.dir / "scene.json");
      for (const ObjectInstance& inst : scene.instances) is_target.push_back(inst.is_target);
    }
    for (const auto& [im_id, image] : s.images) {
      std::map<int, int> counts;
      for (const BopGt& g : image.gts) {
        const bool target = g.gt_id >= static_cast<int>(is_target.size()) || is_target[g.gt_id];
        if (target && g.visib_fract >= 0.1) ++counts[g.obj_id];
      }
      for (const auto& [obj_id, n] : counts) targets.push_back({scene_id, im_id, obj_id, n});
    }
  }
  writer.WriteTargets(targets, TargetsFileName(split));
}

}  // namespace testbed
