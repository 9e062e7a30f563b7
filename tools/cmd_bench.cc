// testbed bench --preset P --detector D --scenes N --seed K --out DIR: the closed loop.
// Scene i is GenerateScene(preset, SceneSeed(K, i)) as in `generate`; each frame is
// rendered once: the frame (with its ground truth) goes to DIR/dataset (BOP, so the run
// can be rescored), the SensorImage alone becomes the detector's Capture. Then results,
// scores, bench.json, a row in the experiment database and an HTML report.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>

#include "detectors/detector.h"
#include "detectors/external.h"
#include "detectors/run_detector.h"
#include "eval/bop_scoring.h"
#include "eval/experiment_db.h"
#include "eval/measures.h"
#include "eval/report.h"
#include "eval/results_io.h"
#include "models/model_library.h"
#include "models/random.h"
#include "scenes/generators.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/detect_common.h"
#include "tools/progress.h"
#include "tools/timing.h"

namespace testbed {
namespace {

void WriteTargets(const BopWriter& writer, const std::string& split) {
  BopReader reader(writer.Root());
  std::vector<BopTarget> targets;
  for (int scene_id : reader.Scenes(split)) {
    const BopScene s = reader.LoadScene(split, scene_id);
    for (const auto& [im_id, image] : s.images) {
      std::map<int, int> counts;
      for (const BopGt& g : image.gts)
        if (g.visib_fract >= 0.1) ++counts[g.obj_id];
      for (const auto& [obj_id, n] : counts) targets.push_back({scene_id, im_id, obj_id, n});
    }
  }
  writer.WriteTargets(targets);
}

}  // namespace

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
  std::string preset_name, detector_name, out_dir, params_file, db_file;
  int scenes = 1, threads = 0;
  std::uint64_t seed = 0;
  bool no_report = false, no_vsd = false;
  app.add_option("--preset", preset_name, "preset name (assets/scenes/NAME.json) or JSON file")->required();
  app.add_option("--detector", detector_name, "detector name (testbed detect --help lists them)")->required();
  app.add_option("--scenes", scenes, "number of scenes")->check(CLI::Range(1, 100000000));
  app.add_option("--seed", seed, "run seed; scene i uses SceneSeed(seed, i)");
  app.add_option("--out", out_dir, "run folder")->required();
  app.add_option("--params", params_file, "JSON file with the detector's parameters");
  app.add_option("--db", db_file, "experiment database (default DIR/../experiments.sqlite)");
  app.add_flag("--no-report", no_report, "skip the HTML report");
  app.add_flag("--no-vsd", no_vsd, "skip VSD in the scores");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  // Validate everything before any work.
  const DetectorInfo& info = FindDetector(detector_name);
  const std::string params_text = ReadParamsFile(params_file);
  const DetectorParams params = ParseDetectorParams(detector_name, params_text);
  const ScenePreset preset = FindPreset(preset_name);
  const bool reference = info.kind == DetectorInfo::Kind::kReference;
  const bool external = info.kind == DetectorInfo::Kind::kExternal;
  if (reference) {
    std::fprintf(stderr, "note: detector '%s' is a %s: it is handed the ground truth\n",
                 detector_name.c_str(), kReferenceNote);
  }

  // The preset's models only (training, FP draws and the dataset's models/).
  const ModelLibrary full = ModelLibrary::Default();
  std::set<int> ids(preset.objects.begin(), preset.objects.end());
  ids.insert(preset.distractors.begin(), preset.distractors.end());
  ModelLibrary lib;
  for (int id : ids) lib.Add(*full.Get(id));

  const std::filesystem::path run = out_dir;
  const std::filesystem::path dataset = run / "dataset";
  std::filesystem::create_directories(run);
  BopWriterOptions wopt;
  wopt.dataset_name = preset.name;
  BopWriter writer(dataset, wopt);
  const std::string split = "test";
  writer.WriteCamera(preset.camera.intrinsics, wopt.depth_scale);
  writer.WriteModels(lib, std::vector<int>(ids.begin(), ids.end()));

  auto oracle = std::make_shared<GroundTruthOracle>();
  std::unique_ptr<Detector> detector;
  double t_train = 0;
  if (!external) {
    detector = reference ? MakeReferenceDetector(detector_name, params_text, oracle)
                         : MakeDetector(detector_name, params_text);
    TrainingRenderOptions topt;
    topt.intrinsics = preset.camera.intrinsics;
    topt.threads = threads;
    TrainingRenderer trainer(lib, topt);
    const double t0 = NowMs();
    detector->Train(lib, trainer);
    t_train = NowMs() - t0;
  }

  Renderer renderer(lib);
  RenderOptions ropt;
  ropt.threads = threads;
  std::vector<PoseEstimate> estimates;
  std::vector<Detection2d> boxes;
  std::vector<double> image_times;
  nlohmann::json image_ids = nlohmann::json::array();
  std::map<std::pair<int, int>, double> time_of;
  std::vector<std::string> warnings;
  double t_gen = 0, t_render = 0, t_write = 0, t_detect = 0;
  bool stopped_at_budget = false;
  Progress bar("bench", scenes);
  const double t_start = NowMs();
  for (int i = 0; i < scenes; ++i) {
    double t0 = NowMs();
    const Scene scene = GenerateScene(preset, lib, SceneSeed(seed, static_cast<std::uint64_t>(i)), &warnings);
    renderer.SetScene(scene);
    t_gen += NowMs() - t0;
    SceneWriter sw = writer.BeginScene(split, i);
    std::vector<Capture> captures;
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      t0 = NowMs();
      const Frame frame = renderer.Render(scene.cameras[k], ropt);
      const double t1 = NowMs();
      t_render += t1 - t0;
      sw.AddFrame(static_cast<int>(k), frame, scene);
      t_write += NowMs() - t1;
      if (reference) oracle->Add(i, static_cast<int>(k), GroundTruthOracle::FromFrame(frame.gt));
      captures.push_back(Capture::FromSensorImage(i, static_cast<int>(k), frame.image));
    }
    t0 = NowMs();
    sw.Finish();
    t_write += NowMs() - t0;
    if (!external) {
      t0 = NowMs();
      const std::vector<TimedDetections> dets = DetectAll(*detector, captures, threads);
      t_detect += NowMs() - t0;
      for (std::size_t k = 0; k < captures.size(); ++k) {
        AppendPoseEstimates(captures[k], dets[k].detections, dets[k].time_s, estimates);
        AppendDetections2d(captures[k], dets[k].detections, dets[k].time_s, boxes);
        image_times.push_back(dets[k].time_s);
        image_ids.push_back({i, static_cast<int>(k)});
        time_of[{i, static_cast<int>(k)}] = dets[k].time_s;
        stopped_at_budget |= dets[k].detections.stopped_at_budget;
      }
    }
    bar.Tick();
  }
  bar.Done();
  WriteTargets(writer, split);
  const std::filesystem::path results = run / "results.csv";
  if (external) {
    const ExternalRun er = RunExternalDetector(params, dataset, split, results);
    t_detect = er.seconds * 1000;
    estimates = ReadPoseResults(er.results_csv);
    if (er.detections_2d) boxes = ReadDetections2d(*er.detections_2d);
  }
  WritePoseResults(estimates, results);
  if (!boxes.empty()) WriteDetections2d(boxes, Detections2dPathFor(results));
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

  // Score.
  double t0 = NowMs();
  BopReader reader(dataset);
  Bop19Options bopt;
  bopt.compute_vsd = !no_vsd;
  bopt.threads = threads;
  const Bop19Scores bop = ScoreBop19(reader, split, estimates, bopt);
  MeasureOptions mopt;
  mopt.image_times = time_of;
  const MeasureScores m = ComputeMeasures(reader, split, estimates, boxes.empty() ? nullptr : &boxes, mopt);
  const double t_score = NowMs() - t0;
  nlohmann::json scores = nlohmann::json::parse(FormatScoresJson(bop, m));
  scores["detector"] = detector_name;
  if (reference) scores["note"] = std::string("detector gt-perturbed is a ") + kReferenceNote;
  WriteJsonAtomic(run / "SCORES.json", scores);

  const double wall_s = (NowMs() - t_start) / 1000;
  nlohmann::json bench = {
      {"kind", "bench"},
      {"preset", preset.name},
      {"detector", detector_name},
      {"detector_description", info.description},
      {"reference", reference},
      {"params", nlohmann::json::parse(params.CanonicalJson())},
      {"seed", seed},
      {"scenes", scenes},
      {"images", m.images},
      {"dataset", std::filesystem::absolute(dataset).string()},
      {"time_per_image_s", image_times},
      {"image_ids", image_ids},
      {"stopped_at_budget", stopped_at_budget},
      {"threads", threads},
      {"time_s", {{"generate_and_bvh", t_gen / 1000}, {"render", t_render / 1000},
                  {"write", t_write / 1000}, {"train", t_train / 1000},
                  {"detect", t_detect / 1000}, {"score", t_score / 1000}, {"wall", wall_s}}},
      {"warnings", warnings}};
  if (reference) bench["note"] = std::string("gt-perturbed: ") + kReferenceNote;
  WriteJsonAtomic(run / "bench.json", bench);

  std::printf("%s%s: %s on %s, %d scenes, %d images: %s\n", run.c_str(),
              reference ? " [reference, not a pipeline]" : "", detector_name.c_str(),
              preset.name.c_str(), scenes, m.images, bop.BriefReport().c_str());
  std::printf("recall %.4f precision %.4f recognition %.4f success %.4f guess %.4f%s | time: "
              "render %.2f s, detect %.2f s, score %.2f s, wall %.1f s\n",
              m.recall, m.precision, m.recognition_rate, m.success_rate, m.guess_score,
              m.detection_rate ? (" detection_rate " + std::to_string(*m.detection_rate)).c_str() : "",
              t_render / 1000, t_detect / 1000, t_score / 1000, wall_s);

  std::filesystem::path run_abs = std::filesystem::absolute(run).lexically_normal();
  if (!run_abs.has_filename()) run_abs = run_abs.parent_path();  // "out/run/"
  const std::filesystem::path db =
      db_file.empty() ? run_abs.parent_path() / "experiments.sqlite" : std::filesystem::path(db_file);
  const std::int64_t run_id = RecordRun(db, run);
  std::printf("experiment database %s: run %lld\n", db.c_str(), static_cast<long long>(run_id));
  if (!no_report) {
    const ReportSummary r = WriteReport(run);
    std::printf("report: %s\n", r.index_html.c_str());
  }
  return 0;
}

}  // namespace testbed
