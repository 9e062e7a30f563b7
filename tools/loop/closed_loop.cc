// The closed loop of bench, sweep and experiment (see closed_loop.h), as named passes:
// models -> dataset (reused, or a writer) -> detector trained -> background captures ->
// scenes (generated, rendered, written; detected) -> results files -> scores -> bench.json.
#include "tools/loop/closed_loop.h"

#include <cstdio>
#include <map>
#include <memory>
#include <set>

#include "core/random.h"
#include "detectors/background.h"
#include "detectors/detector.h"
#include "detectors/external.h"
#include "detectors/run_detector.h"
#include "detectors/run_sensor.h"
#include "eval/results_io.h"
#include "models/model_library.h"
#include "scenes/props.h"
#include "scenes/scene_io.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"
#include "tools/loop/dataset_files.h"
#include "tools/loop/detect_common.h"
#include "tools/loop/files.h"
#include "tools/loop/scene_capture.h"
#include "tools/loop/timing.h"

namespace testbed {
namespace {

const char kSplit[] = "test";

// The models of one run: what detectors train on (the targets only: distractors are
// unknown to them), what scenes are built and rendered from (plus distractors and the
// preset's props: bin walls, floor, person, corridor; never targets, never trained on),
// and the ids the dataset's models/ holds.
struct RunModels {
  ModelLibrary train;
  ModelLibrary scene;
  std::vector<int> dataset_ids;
};

RunModels PrepareModels(const ScenePreset& preset, const ModelLibrary& full) {
  RunModels m;
  std::set<int> ids(preset.objects.begin(), preset.objects.end());
  ids.insert(preset.distractors.begin(), preset.distractors.end());
  for (int id : std::set<int>(preset.objects.begin(), preset.objects.end())) m.train.Add(*full.Get(id));
  for (int id : ids) m.scene.Add(*full.Get(id));
  AddPropModels(preset, &m.scene);
  std::set<int> dataset_ids = ids;
  for (int id : PropIds(preset)) dataset_ids.insert(id);
  m.dataset_ids.assign(dataset_ids.begin(), dataset_ids.end());
  return m;
}

// A dataset written before (ClosedLoopOptions::reuse_dataset): its reader and the scenes
// the run uses. Checks that it is sensed already, has enough scenes and the preset's models.
struct ReusedDataset {
  std::unique_ptr<BopReader> reader;
  std::vector<int> scenes;
};

ReusedDataset OpenReusedDataset(const ClosedLoopOptions& o, int* scenes) {
  ReusedDataset r;
  const std::string where = o.reuse_dataset.string();
  if (!std::filesystem::is_directory(o.reuse_dataset / kSplit)) {
    throw std::runtime_error(where + ": not a BOP dataset (no " + kSplit + "/ folder)");
  }
  r.reader = std::make_unique<BopReader>(o.reuse_dataset);
  r.scenes = r.reader->Scenes(kSplit);
  if (r.scenes.empty()) throw std::runtime_error(where + ": split '" + kSplit + "' has no complete scene");
  if (*scenes == 0) *scenes = static_cast<int>(r.scenes.size());
  if (*scenes > static_cast<int>(r.scenes.size())) {
    throw std::runtime_error(where + ": " + std::to_string(*scenes) + " scenes asked, the dataset has " +
                             std::to_string(r.scenes.size()));
  }
  r.scenes.resize(static_cast<std::size_t>(*scenes));
  const std::map<int, ModelInfo> models = r.reader->ModelsInfo();
  for (int id : o.preset.objects) {
    if (!models.count(id)) {
      throw std::runtime_error(where + "/models/models_info.json: no model " + std::to_string(id) +
                               " of preset " + o.preset.name + " (a dataset of another preset?)");
    }
  }
  return r;
}

// Everything one run holds between its passes.
struct LoopState {
  LoopState(const ClosedLoopOptions& options, ClosedLoopResult& result)
      : o(options), res(result), info(InfoOf(options)),
        params(options.make_detector ? DetectorParams::Parse(options.detector, {}, options.params_text)
                                     : ParseDetectorParams(options.detector, options.params_text)) {}
  // The registry's entry, or a pipeline entry for a caller's own detector.
  static DetectorInfo InfoOf(const ClosedLoopOptions& o) {
    if (!o.make_detector) return FindDetector(o.detector);
    DetectorInfo info;
    info.name = o.detector;
    info.description = "caller-supplied pipeline";
    return info;
  }
  const ClosedLoopOptions& o;
  ClosedLoopResult& res;
  const DetectorInfo info;
  DetectorParams params;  // validated by the caller; parsed once here
  bool reference = false, external = false;
  std::map<std::string, SensorPreset> sensors;  // sensor models by camera sensor name
  RunModels models;
  ReusedDataset reused;
  int scenes = 0;
  std::filesystem::path dataset;
  CameraIntrinsics intrinsics;
  std::unique_ptr<BopWriter> writer;
  std::unique_ptr<Renderer> renderer;  // over models.scene (generated runs only)
  std::shared_ptr<GroundTruthOracle> oracle;
  std::unique_ptr<Detector> detector;
  // Collected over the scenes.
  std::vector<PoseEstimate> estimates;
  std::vector<Detection2d> boxes;
  std::vector<double> image_times;
  nlohmann::json image_ids = nlohmann::json::array();
  std::map<std::pair<int, int>, double> time_of;
  bool stopped_at_budget = false;

  const SensorPreset& SensorOf(const std::string& name) {
    if (o.sensor) return *o.sensor;
    auto it = sensors.find(name);
    if (it == sensors.end()) it = sensors.emplace(name, LoadSensorPreset(name)).first;
    return it->second;
  }
  bool Reuse() const { return !o.reuse_dataset.empty(); }
};

// The dataset the run reads (reused) or writes (RUN/dataset: camera.json and models/), and
// the intrinsics detectors train with.
void OpenDataset(LoopState& s, const std::filesystem::path& run) {
  if (s.Reuse()) s.reused = OpenReusedDataset(s.o, &s.scenes);
  s.intrinsics = s.o.preset.camera.intrinsics;
  if (s.Reuse()) {
    s.intrinsics = s.reused.reader->Camera().intrinsics;
  } else {
    const std::vector<CameraSpec> cams = RigCameras(s.o.preset.camera, 0, Eigen::Isometry3d::Identity());
    if (!cams.empty()) s.intrinsics = ApplyPresetToCamera(cams[0], s.SensorOf(cams[0].sensor)).intrinsics;
  }
  s.dataset = s.Reuse() ? s.o.reuse_dataset : run / "dataset";
  std::filesystem::create_directories(run);
  if (!s.Reuse()) {
    BopWriterOptions wopt;
    wopt.dataset_name = s.o.preset.name;
    s.writer = std::make_unique<BopWriter>(s.dataset, wopt);
    s.writer->WriteCamera(s.intrinsics, wopt.depth_scale);
    s.writer->WriteModels(s.models.scene, s.models.dataset_ids);
  }
}

// The detector made (the reference one with the ground-truth oracle) and trained on the
// targets through a TrainingRenderer. External detectors run after the loop instead.
void TrainDetector(LoopState& s) {
  s.oracle = s.Reuse() ? std::make_shared<GroundTruthOracle>(GroundTruthOracle::FromBop(*s.reused.reader, kSplit))
                       : std::make_shared<GroundTruthOracle>();
  if (s.external) return;
  if (s.o.make_detector) {
    s.detector = s.o.make_detector();
    if (!s.detector) throw std::invalid_argument("make_detector returned no detector");
  } else {
    s.detector = s.reference ? MakeReferenceDetector(s.o.detector, s.o.params_text, s.oracle)
                             : MakeDetector(s.o.detector, s.o.params_text);
  }
  TrainingRenderOptions topt;
  topt.intrinsics = s.intrinsics;
  topt.threads = s.o.threads;
  TrainingRenderer trainer(s.models.train, topt);
  // A detector that trains through the run's sensor (paper 004) is told it: --sensor, else
  // the preset camera's own.
  if (auto* aware = dynamic_cast<RunSensorAware*>(s.detector.get())) aware->SetRunSensor(s.SensorOf(s.o.preset.camera.sensor));
  const double t0 = NowMs();
  s.detector->Train(s.models.train, trainer);
  s.res.t_train = NowMs() - t0;
}

// Between "detector trained" and the first Detect: the place where a detector that
// declares it is handed captures of the same rig and scene without the objects
// (background captures, issue 11), rendered with s.renderer over s.models.scene through
// each camera's sensor model (s.SensorOf). Nothing is rendered here yet.
// Papers 000 and 004: a detector that asks for it (Detector::Background) learns each
// scene's empty rig before it sees the scene: captures of the same cameras and sensors
// with the objects taken out, independent sensor noise per frame (detectors/background.h).
void LearnSceneBackground(LoopState& s, int scene_id, std::uint64_t scene_seed, const Scene& scene) {
  if (s.external) return;
  const BackgroundRequest want = s.detector->Background();
  if (want.frames <= 0) return;
  BackgroundOptions bo;
  bo.frames = want.frames;
  bo.scene_seed = scene_seed;
  bo.sensor = s.o.sensor ? &*s.o.sensor : nullptr;
  bo.threads = s.o.threads;
  bo.flicker_std = want.flicker_std;
  bo.derive_from_one_render = want.colour_only;
  // A trajectory is one moving camera: its first pose is the rig.
  if (s.o.preset.rig.type == RigPreset::Type::kTrajectory) bo.cameras = {0};
  if (want.streamed) {  // one capture at a time: memory holds one render batch
    double learn_ms = 0;
    const double t0 = NowMs();
    RenderBackgroundStream(s.models.scene, scene, scene_id, bo, [&](Capture&& c) {
      const double t1 = NowMs();
      s.detector->LearnBackground(scene_id, {std::move(c)});
      learn_ms += NowMs() - t1;
    });
    s.res.t_render += NowMs() - t0 - learn_ms;
    return;
  }
  const double t0 = NowMs();
  std::vector<Capture> empty = RenderBackground(s.models.scene, scene, scene_id, bo);
  s.res.t_render += NowMs() - t0;
  s.detector->LearnBackground(scene_id, empty);
}

// A reused dataset's scene: the scene file `generate` wrote beside its images.
Scene ReusedScene(const LoopState& s, int scene_id) {
  char name[16];
  std::snprintf(name, sizeof(name), "%06d", scene_id);
  const std::filesystem::path file = s.reused.reader->Root() / kSplit / name / "scene.json";
  if (!std::filesystem::is_regular_file(file)) {
    throw std::runtime_error(file.string() + ": missing; detector '" + s.o.detector +
                             "' learns each scene's background, which needs the scene file");
  }
  return LoadScene(file, s.models.scene);
}

// Detect on the captures of one scene and collect the results.
void DetectScene(LoopState& s, const std::vector<Capture>& captures) {
  const double t0 = NowMs();
  const std::vector<TimedDetections> dets = DetectAll(*s.detector, captures, s.o.threads);
  s.res.t_detect += NowMs() - t0;
  for (std::size_t k = 0; k < captures.size(); ++k) {
    AppendPoseEstimates(captures[k], dets[k].detections, dets[k].time_s, s.estimates);
    AppendDetections2d(captures[k], dets[k].detections, dets[k].time_s, s.boxes);
    s.image_times.push_back(dets[k].time_s);
    s.image_ids.push_back({captures[k].SceneId(), captures[k].ImId()});
    s.time_of[{captures[k].SceneId(), captures[k].ImId()}] = dets[k].time_s;
    s.stopped_at_budget |= dets[k].detections.stopped_at_budget;
  }
}

// Reuse: every scene's sensed images read back and detected.
void DetectReusedScenes(LoopState& s, Progress& bar) {
  for (int i = 0; i < s.scenes; ++i) {
    const double t0 = NowMs();
    const BopScene bop_scene = s.reused.reader->LoadScene(kSplit, s.reused.scenes[static_cast<std::size_t>(i)]);
    std::vector<Capture> captures;
    for (int im_id : bop_scene.ImIds()) captures.push_back(Capture::FromBop(*s.reused.reader, bop_scene, im_id));
    s.res.t_render += NowMs() - t0;  // reading the sensed images stands in for rendering them
    const int scene_id = s.reused.scenes[static_cast<std::size_t>(i)];
    if (!s.external && s.detector->Background().frames > 0) {
      LearnSceneBackground(s, scene_id, SceneSeed(s.o.seed, static_cast<std::uint64_t>(i)), ReusedScene(s, scene_id));
    }
    if (!s.external) DetectScene(s, captures);
    bar.Tick();
  }
}

// Scene i from SceneSeed(seed, i): generated, rendered, written (GenerateAndCaptureScene),
// its captures handed to the detector without ground truth.
void GenerateAndDetectScenes(LoopState& s, Progress& bar) {
  SceneCaptureOptions copt;
  copt.threads = s.o.threads;
  copt.sensor_model = [&](const std::string& name) -> const SensorPreset& { return s.SensorOf(name); };
  SceneCaptureTiming timing;
  const bool video = IsVideoPreset(s.o.preset);
  for (int i = 0; i < s.scenes; ++i) {
    std::vector<SensorImage> images;
    copt.on_frame = [&](int k, const SensorFrame& sframe, const Scene&) {
      if (s.reference) s.oracle->Add(i, k, GroundTruthOracle::FromFrame(sframe.frame.gt));
      images.push_back(sframe.frame.image);
    };
    if (s.o.kind == "sweep") {  // per-scene breakdowns feed the sweep's bootstrap
      char name[32];
      std::snprintf(name, sizeof(name), "%06d", i);
      copt.scene_knob = name;
    }
    const std::uint64_t scene_seed = SceneSeed(s.o.seed, static_cast<std::uint64_t>(i));
    const CapturedScene cs = GenerateAndCaptureScene(s.o.preset, s.models.scene, *s.renderer, *s.writer, i,
                                                     scene_seed, copt, &timing, &s.res.warnings);
    // Captures of a video preset carry their time (Detector::Sequential sees them in order).
    std::vector<Capture> captures;
    for (std::size_t k = 0; k < images.size(); ++k) {
      if (video) images[k].timestamp_s = CaptureTimestamp(s.o.preset, cs.scene, static_cast<int>(k));
      captures.push_back(Capture::FromSensorImage(i, static_cast<int>(k), images[k]));
    }
    LearnSceneBackground(s, i, scene_seed, cs.scene);
    if (!s.external) DetectScene(s, captures);
    bar.Tick();
  }
  s.res.t_gen += timing.layout_ms + timing.physics_ms;
  s.res.t_render += timing.capture_ms;
  s.res.t_stats += timing.stats_ms;
  s.res.t_write += timing.write_ms;
  const double t0 = NowMs();
  WriteAllTargets(*s.writer, kSplit);
  s.res.t_write += NowMs() - t0;
}

// RUN/results.csv (+ results.json with 2D boxes); an external detector runs here, on the
// dataset folder.
void WriteResultsFiles(LoopState& s, const std::filesystem::path& run) {
  const double t_results0 = NowMs();
  const std::filesystem::path results = run / "results.csv";
  if (s.external) {
    const ExternalRun er = RunExternalDetector(s.params, s.dataset, kSplit, results);
    s.res.t_detect = er.seconds * 1000;
    s.estimates = ReadPoseResults(er.results_csv);
    if (er.detections_2d) s.boxes = ReadDetections2d(*er.detections_2d);
    const ExternalImageTimes times = ExternalTimes(s.estimates, BopReader(s.dataset), kSplit, er.seconds);
    for (std::size_t k = 0; k < times.images.size(); ++k) {
      s.image_ids.push_back({times.images[k].first, times.images[k].second});
      s.image_times.push_back(times.seconds[k]);
      s.time_of[times.images[k]] = times.seconds[k];
    }
  }
  WritePoseResults(s.estimates, results);
  if (!s.boxes.empty()) WriteDetections2d(s.boxes, Detections2dPathFor(results));
  if (!s.external) s.res.t_write_results = NowMs() - t_results0;
  for (const auto& w : s.res.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
}

// BOP19 and the measures against the dataset; RUN/SCORES.json.
void ScoreRun(LoopState& s, const std::filesystem::path& run) {
  const double t0 = NowMs();
  BopReader reader(s.dataset);
  Bop19Options bopt;
  bopt.compute_vsd = s.o.compute_vsd;
  bopt.threads = s.o.threads;
  if (s.Reuse()) bopt.scenes = s.reused.scenes;  // the scenes this run used, not the whole dataset
  s.res.bop = ScoreBop19(reader, kSplit, s.estimates, bopt);
  MeasureOptions mopt;
  mopt.image_times = s.time_of;
  mopt.scenes = bopt.scenes;
  s.res.measures = ComputeMeasures(reader, kSplit, s.estimates, s.boxes.empty() ? nullptr : &s.boxes, mopt);
  s.res.t_score = NowMs() - t0;
  nlohmann::json scores = nlohmann::json::parse(FormatScoresJson(s.res.bop, s.res.measures));
  scores["detector"] = s.o.detector;
  if (s.reference) scores["note"] = std::string("detector gt-perturbed is a ") + kReferenceNote;
  if (s.detector) {
    const std::string stats = s.detector->StatisticsJson();
    if (!stats.empty()) scores["detector_stats"] = nlohmann::json::parse(stats);
  }
  WriteJsonAtomic(run / "SCORES.json", scores);
  s.res.scores = scores;
}

// RUN/bench.json: what ran, on which images, how long each part took.
void WriteBenchJson(LoopState& s, const std::filesystem::path& run) {
  const ClosedLoopResult& res = s.res;
  nlohmann::json bench = {
      {"kind", s.o.kind},
      {"preset", s.o.preset.name},
      {"detector", s.o.detector},
      {"detector_description", s.info.description},
      {"reference", s.reference},
      {"params", nlohmann::json::parse(s.params.CanonicalJson())},
      {"seed", s.o.seed},
      {"scenes", s.scenes},
      {"images", res.measures.images},
      {"dataset", std::filesystem::absolute(s.dataset).string()},
      {"reused_dataset", s.Reuse()},
      {"time_per_image_s", s.image_times},
      {"image_ids", s.image_ids},
      {"stopped_at_budget", s.stopped_at_budget},
      {"threads", s.o.threads},
      {"time_s", {{"generate_and_bvh", res.t_gen / 1000}, {"render", res.t_render / 1000},
                  {"write", res.t_write / 1000}, {"train", res.t_train / 1000},
                  {"detect", res.t_detect / 1000}, {"score", res.t_score / 1000}, {"wall", res.wall_s}}},
      {"warnings", res.warnings}};
  bench["time_s"]["scene_stats"] = res.t_stats / 1000;
  if (s.reference) bench["note"] = std::string("gt-perturbed: ") + kReferenceNote;
  for (auto it = s.o.bench_extra.begin(); it != s.o.bench_extra.end(); ++it) bench[it.key()] = it.value();
  WriteJsonAtomic(run / "bench.json", bench);
  s.res.bench = bench;
}

// Per image in (scene, im) order, as RecordRun would read them back from the folder.
void CollectImageResults(LoopState& s) {
  std::map<std::pair<int, int>, ImageResultRow> rows;
  for (const auto& [key, t] : s.time_of) rows[key] = {key.first, key.second, t, 0, 0, 0};
  AddEstimatesToImageResults(s.estimates, &rows);
  for (const auto& [key, r] : rows) s.res.image_results.push_back(r);
}

}  // namespace

ClosedLoopResult RunClosedLoop(const ClosedLoopOptions& o, const std::filesystem::path& run) {
  ClosedLoopResult res;
  LoopState s(o, res);
  s.reference = s.info.kind == DetectorInfo::Kind::kReference;
  s.external = s.info.kind == DetectorInfo::Kind::kExternal;
  res.reference = s.reference;
  s.scenes = o.scenes;

  const double t_setup0 = NowMs();
  std::unique_ptr<ModelLibrary> own_full;
  if (!o.library) own_full = std::make_unique<ModelLibrary>(ModelLibrary::Default());
  s.models = PrepareModels(o.preset, o.library ? *o.library : *own_full);
  OpenDataset(s, run);
  TrainDetector(s);
  if (!s.Reuse()) s.renderer = std::make_unique<Renderer>(s.models.scene);
  res.t_setup = NowMs() - t_setup0 - res.t_train;

  std::unique_ptr<Progress> own_bar;
  Progress* bar = o.progress;
  if (!bar) {
    own_bar = std::make_unique<Progress>("bench", s.scenes);
    bar = own_bar.get();
  }
  const double t_start = NowMs();
  if (s.Reuse()) DetectReusedScenes(s, *bar);
  else GenerateAndDetectScenes(s, *bar);
  if (own_bar) own_bar->Done();
  WriteResultsFiles(s, run);
  ScoreRun(s, run);
  res.wall_s = (NowMs() - t_start) / 1000;
  WriteBenchJson(s, run);
  CollectImageResults(s);
  return res;
}

}  // namespace testbed
