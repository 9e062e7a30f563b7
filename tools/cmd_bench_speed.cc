// testbed bench-speed: the generation speed table (tools/loop/speed_bench.h): flags,
// RunSpeedBench, a text table and the JSON.
#include <cstdio>
#include <fstream>

#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/speed_bench.h"

namespace testbed {
namespace {

// "PRESET" or "PRESET:SENSOR".
SpeedCase ParseCase(const std::string& text) {
  const std::size_t colon = text.find(':');
  SpeedCase c;
  c.preset = text.substr(0, colon);
  if (colon != std::string::npos) c.sensor = text.substr(colon + 1);
  if (c.preset.empty() || (colon != std::string::npos && c.sensor.empty())) {
    throw std::invalid_argument("--case '" + text + "': expected PRESET or PRESET:SENSOR");
  }
  return c;
}

void PrintTable(const nlohmann::json& table) {
  std::printf("%-40s %9s %8s %7s %7s %7s %7s %7s %7s %8s\n", "preset / sensor", "frames/s", "frame_ms",
              "write", "render", "sensor", "layout", "physics", "stats", "x raw");
  for (const nlohmann::json& c : table["cases"]) {
    const nlohmann::json& s = c["share"];
    const std::string name = c["preset"].get<std::string>() + " / " +
                             (c["sensor"].get<std::string>().empty() ? "own" : c["sensor"].get<std::string>());
    auto pct = [&](const char* k) { return 100 * s.value(k, 0.0); };
    std::printf("%-40s %9.2f %8.1f %6.0f%% %6.0f%% %6.0f%% %6.0f%% %6.0f%% %6.0f%% %8.2f\n", name.c_str(),
                c["frames_per_s"].get<double>(), c["frame_ms"].get<double>(), pct("write"), pct("render"),
                pct("sensor"), pct("layout"), pct("physics"), pct("stats"), c["ratio_to_raw"].get<double>());
  }
}

void PrintGrowth(const nlohmann::json& g) {
  std::printf("cost growth (%s): frame = Render with colour, depth, ground truth\n", g["preset"].get<std::string>().c_str());
  for (const nlohmann::json& p : g["instances"]) {
    std::printf("  %5d instances: %8.2f ms (raw %.2f ms, %.2fx), SetScene %.1f ms, %zu unique triangles\n",
                p["count"].get<int>(), p["render_ms"].get<double>(), p["raw_ms"].get<double>(),
                p["ratio_to_raw"].get<double>(), p["set_scene_ms"].get<double>(), p["triangles"].get<std::size_t>());
  }
  for (const nlohmann::json& p : g["unique_triangles"]) {
    std::printf("  %10ld unique triangles (%zu instances): %8.2f ms (raw %.2f ms, %.2fx; %.2fx the original "
                "scene's frame), BVH build %.0f ms, %.0f MB BVH, %.0f MB resident\n",
                p["unique_triangles"].get<long>(), p["instances"].get<std::size_t>(),
                p["render_ms"].get<double>(), p["raw_ms"].get<double>(), p["ratio_to_raw"].get<double>(),
                p["ratio_to_original"].get<double>(), p["set_scene_ms"].get<double>(),
                p["bvh_bytes"].get<double>() / 1e6, p["rss_bytes"].get<double>() / 1e6);
  }
  for (const nlohmann::json& p : g["resolution"]) {
    std::printf("  %4d x %4d: %8.2f ms (raw %.2f ms, %.2fx), %.1f ns/pixel\n", p["width"].get<int>(),
                p["height"].get<int>(), p["render_ms"].get<double>(), p["raw_ms"].get<double>(),
                p["ratio_to_raw"].get<double>(), p["ns_per_pixel"].get<double>());
  }
}

}  // namespace

int RunBenchSpeed(int argc, char** argv) {
  CLI::App app{"Generation speed: `testbed generate` (full BOP output) of each case, --runs times "
               "into fresh folders; medians of frames/s and of the time shares, and the frame time "
               "as a ratio to raw Embree depth (Renderer::RawDepth of the case's first camera) "
               "measured in the same run. Prints a table and the JSON (also to --json).",
               "testbed bench-speed"};
  std::vector<std::string> case_args;
  SpeedBenchOptions o;
  std::string work_dir, json_file;
  app.add_option("--case", case_args,
                 "PRESET[:SENSOR], repeatable (default: tabletop_basic:ideal, textured_groceries:kinect_v1, "
                 "tools_textureless:kinect_v1, tabletop_quarter_sphere:structured_light_hq)");
  app.add_option("--scenes", o.scenes, "scenes per run")->check(CLI::Range(1, 100000));
  app.add_option("--runs", o.runs, "runs per case (medians)")->check(CLI::Range(1, 1000));
  app.add_option("--seed", o.seed, "run seed")->check(SeedValue());
  app.add_option("--png-level", o.png_level, "PNG compression level 0-9")->check(CLI::Range(0, 9));
  app.add_option("--raw-repeats", o.raw_repeats, "RawDepth calls per run")->check(CLI::Range(1, 100000));
  app.add_option("--work-dir", work_dir, "datasets are written here and removed (default: a temp folder)");
  app.add_flag("--keep", o.keep_datasets, "keep the datasets");
  app.add_option("--json", json_file, "also write the JSON to this file");
  bool growth = false, skip_generate = false;
  CostGrowthOptions g;
  app.add_flag("--growth", growth,
               "also the cost growth of one frame: instances 10 / 100 / 1000 (copies of scene 0's), "
               "unique triangles 300k / 3M / 30M (scene 0's models midpoint-subdivided: same instances and picture), "
               "resolution VGA / 720p / 1080p / 4K; BVH build time, BVH and resident memory at each point");
  app.add_option("--growth-instances", g.instances, "instance counts of the cost growth")->expected(1, 20);
  app.add_option("--growth-unique-triangles", g.unique_triangles, "unique-triangle targets of the cost growth")
      ->expected(1, 20);
  app.add_option("--growth-preset", g.preset, "preset of the cost growth (default tabletop_basic)");
  app.add_flag("--skip-generate", skip_generate, "only the cost growth (with --growth)");
  AddThreadsFlag(app, o.threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  if (!case_args.empty()) {
    o.cases.clear();
    for (const std::string& a : case_args) o.cases.push_back(ParseCase(a));
  }
  o.work_dir = work_dir.empty() ? std::filesystem::temp_directory_path() / "testbed_bench_speed"
                                : std::filesystem::path(work_dir);
  o.on_run = [&](std::size_t k, int r, const nlohmann::json& t) {
    std::fprintf(stderr, "%s %s run %d: %.2f frames/s\n", o.cases[k].preset.c_str(), o.cases[k].sensor.c_str(),
                 r + 1, t.value("frames_per_s", 0.0));
  };
  if (skip_generate && !growth) throw std::invalid_argument("--skip-generate needs --growth");
  nlohmann::json table = skip_generate ? nlohmann::json::object() : RunSpeedBench(o);
  if (!skip_generate) PrintTable(table);
  if (growth) {
    g.seed = o.seed;
    g.threads = o.threads;
    table["cost_growth"] = RunCostGrowth(g);
    PrintGrowth(table["cost_growth"]);
  }
  std::printf("%s\n", nlohmann::json{{"bench_speed", table}}.dump().c_str());
  if (!json_file.empty()) {
    std::ofstream f(json_file);
    f << table.dump(2) << "\n";
    if (!f) throw std::runtime_error(json_file + ": cannot write");
  }
  return 0;
}

}  // namespace testbed
