// The closed loop of bench and sweep (see closed_loop.h).
#include "tools/closed_loop.h"

#include <cstdio>
#include <map>
#include <memory>
#include <set>

#include "detectors/detector.h"
#include "detectors/external.h"
#include "detectors/run_detector.h"
#include "eval/results_io.h"
#include "models/model_library.h"
#include "core/random.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/occlusion_targeting.h"
#include "sim/renderer.h"
#include "sim/scene_stats.h"
#include "tools/cli_common.h"
#include "tools/dataset_common.h"
#include "tools/detect_common.h"
#include "tools/timing.h"

namespace testbed {

ClosedLoopResult RunClosedLoop(const ClosedLoopOptions& o, const std::filesystem::path& run) {
  ClosedLoopResult res;
  const ScenePreset& preset = o.preset;
  const DetectorInfo& info = FindDetector(o.detector);
  const DetectorParams params = ParseDetectorParams(o.detector, o.params_text);
  const bool reference = info.kind == DetectorInfo::Kind::kReference;
  const bool external = info.kind == DetectorInfo::Kind::kExternal;
  res.reference = reference;
  const int threads = o.threads;

  // The preset's models only (training, FP draws and the dataset's models/).
  const double t_setup0 = NowMs();
  std::unique_ptr<ModelLibrary> own_full;
  if (!o.library) own_full = std::make_unique<ModelLibrary>(ModelLibrary::Default());
  const ModelLibrary& full = o.library ? *o.library : *own_full;
  std::set<int> ids(preset.objects.begin(), preset.objects.end());
  ids.insert(preset.distractors.begin(), preset.distractors.end());
  ModelLibrary lib;  // what detectors train on: the targets only (distractors are unknown)
  for (int id : std::set<int>(preset.objects.begin(), preset.objects.end())) lib.Add(*full.Get(id));
  // What the scenes are built and rendered from: plus the preset's props (bin walls,
  // floor, person, corridor; never targets, never trained on).
  ModelLibrary scene_lib;
  for (int id : ids) scene_lib.Add(*full.Get(id));
  AddPropModels(preset, &scene_lib);
  std::set<int> dataset_ids = ids;
  for (int id : PropIds(preset)) dataset_ids.insert(id);

  // Sensor models by camera sensor name (sensor_model only).
  std::map<std::string, SensorPreset> sensors;
  auto sensor_of = [&](const std::string& name) -> const SensorPreset& {
    if (o.sensor) return *o.sensor;
    auto it = sensors.find(name);
    if (it == sensors.end()) it = sensors.emplace(name, LoadSensorPreset(name)).first;
    return it->second;
  };
  const bool reuse = !o.reuse_dataset.empty();
  const std::string split = "test";
  std::unique_ptr<BopReader> reused;  // the reused dataset (reuse only)
  std::vector<int> reused_scenes;
  int scenes = o.scenes;
  if (reuse) {
    if (o.sensor) throw std::invalid_argument("a reused dataset is already sensed: no sensor override");
    const std::string where = o.reuse_dataset.string();
    if (!std::filesystem::is_directory(o.reuse_dataset / split)) {
      throw std::runtime_error(where + ": not a BOP dataset (no " + split + "/ folder)");
    }
    reused = std::make_unique<BopReader>(o.reuse_dataset);
    reused_scenes = reused->Scenes(split);
    if (reused_scenes.empty()) throw std::runtime_error(where + ": split '" + split + "' has no complete scene");
    if (scenes == 0) scenes = static_cast<int>(reused_scenes.size());
    if (scenes > static_cast<int>(reused_scenes.size())) {
      throw std::runtime_error(where + ": " + std::to_string(scenes) + " scenes asked, the dataset has " +
                               std::to_string(reused_scenes.size()));
    }
    reused_scenes.resize(static_cast<std::size_t>(scenes));
    const std::map<int, ModelInfo> models = reused->ModelsInfo();
    for (int id : preset.objects) {
      if (!models.count(id)) {
        throw std::runtime_error(where + "/models/models_info.json: no model " + std::to_string(id) +
                                 " of preset " + preset.name + " (a dataset of another preset?)");
      }
    }
  }
  CameraIntrinsics intrinsics = preset.camera.intrinsics;
  if (reuse) {
    intrinsics = reused->Camera().intrinsics;
  } else {
    const std::vector<CameraSpec> cams = RigCameras(preset.camera, 0, Eigen::Isometry3d::Identity());
    if (!cams.empty()) intrinsics = ApplyPresetToCamera(cams[0], sensor_of(cams[0].sensor)).intrinsics;
  }

  const std::filesystem::path dataset = reuse ? o.reuse_dataset : run / "dataset";
  std::filesystem::create_directories(run);
  BopWriterOptions wopt;
  wopt.dataset_name = preset.name;
  std::unique_ptr<BopWriter> writer;
  if (!reuse) {
    writer = std::make_unique<BopWriter>(dataset, wopt);
    writer->WriteCamera(intrinsics, wopt.depth_scale);
    writer->WriteModels(scene_lib, std::vector<int>(dataset_ids.begin(), dataset_ids.end()));
  }

  auto oracle = reuse ? std::make_shared<GroundTruthOracle>(GroundTruthOracle::FromBop(*reused, split))
                     : std::make_shared<GroundTruthOracle>();
  std::unique_ptr<Detector> detector;
  if (!external) {
    detector = reference ? MakeReferenceDetector(o.detector, o.params_text, oracle)
                         : MakeDetector(o.detector, o.params_text);
    TrainingRenderOptions topt;
    topt.intrinsics = intrinsics;
    topt.threads = threads;
    TrainingRenderer trainer(lib, topt);
    const double t0 = NowMs();
    detector->Train(lib, trainer);
    res.t_train = NowMs() - t0;
  }

  Renderer renderer(scene_lib);
  res.t_setup = NowMs() - t_setup0 - res.t_train;
  RenderOptions ropt;
  ropt.threads = threads;
  std::vector<PoseEstimate> estimates;
  std::vector<Detection2d> boxes;
  std::vector<double> image_times;
  nlohmann::json image_ids = nlohmann::json::array();
  std::map<std::pair<int, int>, double> time_of;
  std::vector<std::string>& warnings = res.warnings;
  bool stopped_at_budget = false;
  std::unique_ptr<Progress> own_bar;
  Progress* bar = o.progress;
  if (!bar) {
    own_bar = std::make_unique<Progress>("bench", scenes);
    bar = own_bar.get();
  }
  const double t_start = NowMs();
  // Detect on the captures of one scene and collect the results.
  auto detect_scene = [&](const std::vector<Capture>& captures) {
    const double t0 = NowMs();
    const std::vector<TimedDetections> dets = DetectAll(*detector, captures, threads);
    res.t_detect += NowMs() - t0;
    for (std::size_t k = 0; k < captures.size(); ++k) {
      AppendPoseEstimates(captures[k], dets[k].detections, dets[k].time_s, estimates);
      AppendDetections2d(captures[k], dets[k].detections, dets[k].time_s, boxes);
      image_times.push_back(dets[k].time_s);
      image_ids.push_back({captures[k].SceneId(), captures[k].ImId()});
      time_of[{captures[k].SceneId(), captures[k].ImId()}] = dets[k].time_s;
      stopped_at_budget |= dets[k].detections.stopped_at_budget;
    }
  };
  for (int i = 0; reuse && i < scenes; ++i) {
    const double t0 = NowMs();
    const BopScene bop_scene = reused->LoadScene(split, reused_scenes[static_cast<std::size_t>(i)]);
    std::vector<Capture> captures;
    for (int im_id : bop_scene.ImIds()) captures.push_back(Capture::FromBop(*reused, bop_scene, im_id));
    res.t_render += NowMs() - t0;  // reading the sensed images stands in for rendering them
    if (!external) detect_scene(captures);
    bar->Tick();
  }
  for (int i = 0; !reuse && i < scenes; ++i) {
    double t0 = NowMs();
    const std::uint64_t scene_seed = SceneSeed(o.seed, static_cast<std::uint64_t>(i));
    Scene scene;
    OcclusionTargetingResult targeting;
    const bool targeted = preset.target_visib;
    if (targeted) {
      OcclusionTargetingOptions topt;
      topt.visib_fract = preset.visib_fract;
      topt.attempts = preset.visib_attempts;
      topt.threads = threads;
      targeting = GenerateWithOcclusion(preset, scene_lib, renderer, scene_seed, topt, &warnings);
      scene = targeting.scene;
    } else {
      scene = GenerateScene(preset, scene_lib, scene_seed, &warnings);
      renderer.SetScene(scene);
    }
    // A moving scene (a walking person): each camera sees the time step it belongs to.
    const bool moving = HasMotion(scene);
    int current_frame = -1;
    Scene frame_scene;  // SceneAtFrame(scene, current_frame) of a moving scene
    res.t_gen += NowMs() - t0;
    SceneWriter sw = writer->BeginScene(split, i);
    std::vector<Capture> captures;
    std::vector<FrameStats> frame_stats;
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      t0 = NowMs();
      if (moving && scene.cameras[k].frame != current_frame) {
        current_frame = scene.cameras[k].frame;
        frame_scene = SceneAtFrame(scene, current_frame);
        renderer.SetScene(frame_scene);
      }
      const Scene& seen = moving ? frame_scene : scene;
      const SensorFrame sframe =
          SensorSimulator(renderer, sensor_of(scene.cameras[k].sensor))
              .Capture(scene.cameras[k], ropt, HashKey({scene_seed, 0x5E45ull}), static_cast<int>(k));
      const Frame& frame = sframe.frame;
      const double t1 = NowMs();
      res.t_render += t1 - t0;
      frame_stats.push_back(ComputeFrameStats(frame, seen, ClutterOptions{}));
      res.t_stats += NowMs() - t1;
      const double t2 = NowMs();
      sw.AddSensorFrame(static_cast<int>(k), sframe, seen);
      res.t_write += NowMs() - t2;
      if (reference) oracle->Add(i, static_cast<int>(k), GroundTruthOracle::FromFrame(frame.gt));
      captures.push_back(Capture::FromSensorImage(i, static_cast<int>(k), frame.image));
    }
    t0 = NowMs();
    SaveScene(scene, sw.PartialDir() / "scene.json");
    nlohmann::json stats = SceneStatsJson(i, scene_seed, scene, frame_stats, targeted ? &targeting : nullptr);
    if (o.kind == "sweep") {  // per-scene breakdowns feed the sweep's bootstrap
      char name[32];
      std::snprintf(name, sizeof(name), "%06d", i);
      stats["knobs"]["scene"] = name;
    }
    WriteJsonAtomic(sw.PartialDir() / "scene_stats.json", stats);
    sw.Finish();
    res.t_write += NowMs() - t0;
    if (!external) detect_scene(captures);
    bar->Tick();
  }
  if (own_bar) own_bar->Done();
  if (writer) {
    const double t0 = NowMs();
    WriteAllTargets(*writer, split);
    res.t_write += NowMs() - t0;
  }
  const double t_results0 = NowMs();
  const std::filesystem::path results = run / "results.csv";
  if (external) {
    const ExternalRun er = RunExternalDetector(params, dataset, split, results);
    res.t_detect = er.seconds * 1000;
    estimates = ReadPoseResults(er.results_csv);
    if (er.detections_2d) boxes = ReadDetections2d(*er.detections_2d);
  }
  WritePoseResults(estimates, results);
  if (!boxes.empty()) WriteDetections2d(boxes, Detections2dPathFor(results));
  if (!external) res.t_write_results = NowMs() - t_results0;
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

  // Score.
  double t0 = NowMs();
  BopReader reader(dataset);
  Bop19Options bopt;
  bopt.compute_vsd = o.compute_vsd;
  bopt.threads = threads;
  res.bop = ScoreBop19(reader, split, estimates, bopt);
  MeasureOptions mopt;
  mopt.image_times = time_of;
  res.measures = ComputeMeasures(reader, split, estimates, boxes.empty() ? nullptr : &boxes, mopt);
  res.t_score = NowMs() - t0;
  const MeasureScores& m = res.measures;
  nlohmann::json scores = nlohmann::json::parse(FormatScoresJson(res.bop, m));
  scores["detector"] = o.detector;
  if (reference) scores["note"] = std::string("detector gt-perturbed is a ") + kReferenceNote;
  if (detector) {
    const std::string stats = detector->StatisticsJson();
    if (!stats.empty()) scores["detector_stats"] = nlohmann::json::parse(stats);
  }
  WriteJsonAtomic(run / "SCORES.json", scores);
  res.scores = scores;

  res.wall_s = (NowMs() - t_start) / 1000;
  nlohmann::json bench = {
      {"kind", o.kind},
      {"preset", preset.name},
      {"detector", o.detector},
      {"detector_description", info.description},
      {"reference", reference},
      {"params", nlohmann::json::parse(params.CanonicalJson())},
      {"seed", o.seed},
      {"scenes", scenes},
      {"images", m.images},
      {"dataset", std::filesystem::absolute(dataset).string()},
      {"reused_dataset", reuse},
      {"time_per_image_s", image_times},
      {"image_ids", image_ids},
      {"stopped_at_budget", stopped_at_budget},
      {"threads", threads},
      {"time_s", {{"generate_and_bvh", res.t_gen / 1000}, {"render", res.t_render / 1000},
                  {"write", res.t_write / 1000}, {"train", res.t_train / 1000},
                  {"detect", res.t_detect / 1000}, {"score", res.t_score / 1000}, {"wall", res.wall_s}}},
      {"warnings", warnings}};
  bench["time_s"]["scene_stats"] = res.t_stats / 1000;
  if (reference) bench["note"] = std::string("gt-perturbed: ") + kReferenceNote;
  for (auto it = o.bench_extra.begin(); it != o.bench_extra.end(); ++it) bench[it.key()] = it.value();
  WriteJsonAtomic(run / "bench.json", bench);
  res.bench = bench;
  std::map<std::pair<int, int>, ImageResultRow> rows;
  for (const auto& [key, t] : time_of) rows[key] = {key.first, key.second, t, 0, 0, 0};
  AddEstimatesToImageResults(estimates, &rows);
  for (const auto& [key, r] : rows) res.image_results.push_back(r);
  return res;
}

}  // namespace testbed
