// testbed sweep --preset P --detector D --vary KEY=a:b:step [--vary ...] --scenes N --seed K
// --out DIR: flags, then the library (tools/loop/sweep.h, the knobs in
// tools/loop/sweep_knobs.h), then the table on stdout.
#include <cstdio>

#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/sweep.h"

namespace testbed {
namespace {

using nlohmann::json;

// The points, the breaking points and the timing of a finished sweep call.
void PrintSweepSummary(const SweepResult& r, const SweepOptions& o) {
  const json& sweep = r.sweep;
  const BreakRule& rule = r.rule;
  const bool reference = sweep["reference"].get<bool>();
  const bool complete = sweep["complete"].get<bool>();
  const std::size_t done = sweep["points_done"].get<std::size_t>();
  std::printf("%s%s: %s on %s, %d grid points (%d run now, %d kept%s), %d scenes each\n", r.dir.c_str(),
              reference ? " [reference, not a pipeline]" : "", o.detector.c_str(),
              sweep["preset"].get<std::string>().c_str(), r.points_total, r.points_run, r.points_kept,
              complete ? "" : (", " + std::to_string(r.points_total - done) + " to do").c_str(), o.scenes);
  for (const json& row : sweep["points"]) {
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
  for (const json& b : sweep["breaking_points"]) {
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
  if (r.points_run == 0) {
    std::printf("timing: wall %.2f s, no grid point run now (every one of this shard was finished)\n",
                t["wall"].get<double>());
  } else {
    std::printf("timing: wall %.2f s = generate/render/write/stats %.2f s + train/detect %.2f s + score %.2f s + "
                "sweep overhead %.3f s (%.2f %% of wall)\n",
                t["wall"].get<double>(), t["generate_render_write_stats"].get<double>(),
                t["train_detect"].get<double>(), t["score"].get<double>(), t["overhead"].get<double>(),
                100 * t["overhead_fraction"].get<double>());
  }
  std::printf("experiment database %s; table %s\n", r.db.c_str(), (r.dir / "sweep.json").c_str());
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
  app.add_option("--seed", seed, "run seed; scene i uses SceneSeed(seed, i) at every point")->check(SeedValue());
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
  SweepOptions o;
  o.preset = preset_name;
  o.detector = detector_name;
  o.vary = vary;
  o.scenes = scenes;
  o.seed = seed;
  o.out = out_dir;
  o.params_file = params_file;
  o.params_from_study = from_study;
  o.sensor = sensor_name;
  o.break_rule = break_arg;
  o.break_axis = break_axis;
  o.shard = shard_arg;
  o.max_points = max_points;
  o.bootstrap_resamples = resamples;
  o.db = db_file;
  o.report = !no_report;
  o.vsd = !no_vsd;
  o.threads = threads;
  const SweepBase base = LoadSweepBase(o);
  if (list_keys) {
    for (const std::string& k : base.keys) std::printf("%s\n", k.c_str());
    return 0;
  }
  const SweepResult r = RunKnobSweep(o, base);
  if (!r.report_html.empty()) std::printf("report: %s\n", r.report_html.c_str());
  PrintSweepSummary(r, o);
  return 0;
}

}  // namespace testbed
