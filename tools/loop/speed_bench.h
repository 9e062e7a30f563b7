#pragma once
// The generation speed table of issue 21, regenerated: for each (preset, sensor) case,
// `runs` runs of GenerateDataset (the library behind `testbed generate`, full BOP output)
// into fresh folders, their frames/s and time shares (the generate_timing line), medians
// over the runs, and the raw Embree depth time (Renderer::RawDepth, rtcIntersect16 packets,
// hit distance only) of the case's first camera measured in the same run, so the frame
// time is also given as a ratio to the ray caster's floor. `testbed bench-speed` prints it.
//
//   SpeedBenchOptions o;                       // defaults: the four cases
//   o.work_dir = "/tmp/speed";  o.runs = 3;
//   nlohmann::json table = RunSpeedBench(o);   // {"cases": [{...}, ...], ...}
//
// Every figure is wall clock on the machine as it is: run it on an idle machine (a busy
// one changes frames/s, and less the shares and ratios).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace testbed {

struct SpeedCase {
  std::string preset;  // name (assets/scenes/NAME.json) or file
  std::string sensor;  // sensor model for every camera; "" = each camera's own
};

// The rows of issue 21's table.
std::vector<SpeedCase> DefaultSpeedCases();

struct SpeedBenchOptions {
  std::vector<SpeedCase> cases = DefaultSpeedCases();
  int scenes = 10;        // per run
  int runs = 3;           // medians over these
  std::uint64_t seed = 1; // scene i of every run: SceneSeed(seed, i)
  int threads = 0;        // 0 = all cores
  int png_level = 1;
  int raw_repeats = 10;   // RawDepth calls per run (median)
  std::filesystem::path work_dir;  // datasets go to work_dir/CASE_RUN and are removed after
  bool keep_datasets = false;
  // Called after each run with (case index, run index, that run's generate_timing).
  std::function<void(std::size_t, int, const nlohmann::json&)> on_run;
  // False with *error naming the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

// {"scenes", "runs", "seed", "threads", "png_level", "cases": [{"preset", "sensor",
//   "frames_per_s" (median), "frame_ms" (median of 1000 / frames_per_s), "share" (median of
//   each part), "raw_embree_depth_ms" (median), "ratio_to_raw" (frame_ms / raw ms),
//   "runs": [generate_timing of each run]}]}. Throws std::invalid_argument on bad options
//   and what GenerateDataset throws.
nlohmann::json RunSpeedBench(const SpeedBenchOptions& options);

// Cost growth of one frame (Renderer::Render with colour, depth and ground truth, and
// RawDepth) on scene 0 of `preset`: its instances copied (same models, random positions
// and yaw over the area the originals span, 1.5x wider) to each count of `instances`, at
// the preset's resolution; the unique geometry grown to each of `unique_triangles` (every
// model of scene 0 replaced by a midpoint-subdivided copy: the same instances, surfaces
// and picture, with that many distinct triangles for Embree; the ratio is to the
// original scene's frame); and the original scene at each of
// `resolutions` (same field of view: focal lengths scaled with the width, principal point
// at the centre). BVH build time (SetScene), BVH bytes and the process's resident memory
// are recorded at every point.
struct CostGrowthOptions {
  std::string preset = "tabletop_basic";
  std::vector<int> instances = {10, 100, 1000};
  std::vector<long> unique_triangles = {300000, 3000000, 30000000};
  std::vector<std::pair<int, int>> resolutions = {{640, 480}, {1280, 720}, {1920, 1080}, {3840, 2160}};
  int repeats = 5;  // renders per point (median)
  std::uint64_t seed = 1;
  int threads = 0;
  bool IsValid(std::string* error) const;
};

// {"preset", "instances": [{"count", "render_ms", "raw_ms", "ratio_to_raw",
//   "set_scene_ms", "triangles", "bvh_bytes", "rss_bytes"}], "unique_triangles": [{"target",
//   "unique_triangles", "instances", "render_ms", "raw_ms", "ratio_to_raw", "set_scene_ms",
//   "bvh_bytes", "rss_bytes", "original_render_ms", "ratio_to_original"}], "resolution": [{"width", "height", "render_ms", "raw_ms",
//   "ratio_to_raw", "ns_per_pixel"}]} (medians).
nlohmann::json RunCostGrowth(const CostGrowthOptions& options);

}  // namespace testbed
