// testbed bench --preset P --detector D --scenes N --seed K --out DIR: the closed loop.
// Scene i is GenerateScene(preset, SceneSeed(K, i)) as in `generate`; each frame is
// rendered once: the frame (with its ground truth) goes to DIR/dataset (BOP, so the run
// can be rescored), the SensorImage alone becomes the detector's Capture. Then results,
// scores, bench.json (tools/loop/closed_loop.h, shared with `testbed sweep`), a row in the
// experiment database and an HTML report.
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "detectors/detector.h"
#include "detectors/plugin.h"
#include "eval/bop_scoring.h"
#include "eval/experiment_db.h"
#include "eval/measures.h"
#include "eval/report.h"
#include "scenes/generators.h"
#include "sim/sensor.h"
#include "tools/cli_common.h"
#include "tools/loop/closed_loop.h"
#include "tools/commands.h"
#include "tools/loop/detect_common.h"
#include "tools/loop/run_identity.h"

namespace testbed {

int RunBench(int argc, char** argv) {
  CLI::App app{
      "Closed loop in memory: generate N scenes of a preset (scene i from SceneSeed(seed, i), "
      "as `testbed generate`), render them, give the detector captures without ground truth, "
      "and score its results. Writes DIR/dataset (BOP), DIR/results.csv (+ results.json with "
      "2D boxes), DIR/SCORES.json (as `testbed eval`), DIR/bench.json (preset, detector, "
      "params, seed, scenes, per-image times, time split), a row in the experiment database "
      "(--db, default DIR/../experiments.sqlite) and DIR/report/index.html. The gt-perturbed "
      "detector is a reference, not a pipeline: it alone is handed the renderer's ground "
      "truth, and every output says so.",
      "testbed bench"};
  std::string preset_name, detector_name, out_dir, params_file, db_file, sensor_name, dataset_dir;
  int scenes = 1, threads = 0;
  std::uint64_t seed = 0;
  bool no_report = false, no_vsd = false;
  std::vector<std::string> plugins;
  app.add_option("--preset", preset_name, "preset name (assets/scenes/NAME.json) or JSON file")->required();
  app.add_option("--detector", detector_name, "detector name (testbed detect --help lists them)")->required();
  app.add_option("--scenes", scenes, "number of scenes")->check(CLI::Range(1, 100000000));
  app.add_option("--seed", seed, "run seed; scene i uses SceneSeed(seed, i)")->check(SeedValue());
  app.add_option("--out", out_dir, "run folder")->required();
  app.add_option("--params", params_file, "JSON file with the detector's parameters");
  app.add_option("--sensor", sensor_name,
                 "sensor model for every camera (name or file; default: each camera's own)");
  app.add_option("--dataset", dataset_dir,
                 "detect on and score this BOP dataset of the preset (from `testbed generate` or an "
                 "earlier bench's DIR/dataset) instead of generating one; --scenes then caps the "
                 "scenes used (default: all), --seed and --sensor do not apply");
  app.add_option("--db", db_file, "experiment database (default DIR/../experiments.sqlite)");
  app.add_flag("--no-report", no_report, "skip the HTML report");
  app.add_flag("--no-vsd", no_vsd, "skip VSD in the scores");
  app.add_option("--plugin", plugins,
                 "shared library registering out-of-tree detectors (python/README.md); repeatable");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  for (const std::string& plugin : plugins) LoadDetectorPlugin(plugin);

  // Validate everything before any work.
  const DetectorInfo& info = FindDetector(detector_name);
  const std::string params_text = ReadParamsFile(params_file);
  ParseDetectorParams(detector_name, params_text);
  const ScenePreset preset = FindPreset(preset_name);
  const bool reference = info.kind == DetectorInfo::Kind::kReference;
  if (reference) {
    std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n",
                 detector_name.c_str(), kReferenceNote);
  }

  ClosedLoopOptions loop;
  if (!sensor_name.empty()) {
    try {
      loop.sensor = LoadSensorPreset(sensor_name);
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(std::string("--sensor: ") + e.what());
    }
  }
  loop.preset = preset;
  loop.detector = detector_name;
  loop.params_text = params_text;
  loop.scenes = scenes;
  loop.seed = seed;
  if (!dataset_dir.empty()) {
    if (!sensor_name.empty()) throw std::invalid_argument("--sensor does not apply with --dataset (its images are sensed)");
    loop.reuse_dataset = dataset_dir;
    if (app.count("--scenes") == 0) loop.scenes = 0;
  }
  loop.threads = threads;
  loop.compute_vsd = !no_vsd;
  const std::filesystem::path run = out_dir;
  std::filesystem::path run_abs = std::filesystem::absolute(run).lexically_normal();
  if (!run_abs.has_filename()) run_abs = run_abs.parent_path();  // "out/run/"
  const std::filesystem::path db =
      db_file.empty() ? run_abs.parent_path() / "experiments.sqlite" : std::filesystem::path(db_file);
  ExperimentDb::Open(db);  // a corrupt or read-only database fails now, not after the work
  ClaimRunFolder(run, BenchRunIdentity(loop, sensor_name));  // never into another run's or a user's folder
  const ClosedLoopResult res = RunClosedLoop(loop, run);
  const MeasureScores& m = res.measures;
  const Bop19Scores& bop = res.bop;
  const double t_render = res.t_render, t_detect = res.t_detect, t_score = res.t_score, wall_s = res.wall_s;

  std::printf("%s%s: %s on %s, %d scenes, %d images: %s\n", run.c_str(),
              reference ? " [reference, not a pipeline]" : "", detector_name.c_str(),
              preset.name.c_str(), res.bench.value("scenes", scenes), m.images, bop.BriefReport().c_str());
  std::printf("recall %.4f precision %.4f recognition %.4f success %.4f guess %.4f%s | time: "
              "render %.2f s, detect %.2f s, score %.2f s, wall %.1f s\n",
              m.recall, m.precision, m.recognition_rate, m.success_rate, m.guess_score,
              m.detection_rate ? (" detection_rate " + std::to_string(*m.detection_rate)).c_str() : "",
              t_render / 1000, t_detect / 1000, t_score / 1000, wall_s);

  const std::int64_t run_id = RecordRun(db, run);
  std::printf("experiment database %s: run %lld\n", db.c_str(), static_cast<long long>(run_id));
  if (!no_report) {
    const ReportSummary r = WriteReport(run);
    std::printf("report: %s\n", r.index_html.c_str());
  }
  return 0;
}

}  // namespace testbed
