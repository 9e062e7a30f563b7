// A detector over a BOP dataset split (see detect_dataset.h), as passes: the detector run
// (external: once over the dataset; otherwise trained, then scene by scene) -> results
// files -> OUT.detect.json.
#include "tools/loop/detect_dataset.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>

#include "detectors/detector.h"
#include "detectors/external.h"
#include "detectors/run_detector.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"
#include "tools/loop/detect_common.h"
#include "tools/loop/files.h"
#include "tools/loop/timing.h"
#include "tools/progress.h"

namespace testbed {
namespace {

// What the run collects.
struct DetectRun {
  std::vector<PoseEstimate> estimates;
  std::vector<Detection2d> boxes;
  std::vector<double> image_times;
  double t_train = 0, t_detect = 0;  // ms
  bool stopped_at_budget = false;
  bool results_written = false;  // the external program's CSV is already at --out
};

void RunExternal(const DetectorParams& params, const DetectDatasetOptions& o, const BopReader& reader,
                 DetectRun& run, nlohmann::json& summary) {
  const ExternalRun er = RunExternalDetector(params, o.dataset.string(), o.split, o.out);
  run.estimates = ReadPoseResults(er.results_csv);
  if (er.detections_2d) run.boxes = ReadDetections2d(*er.detections_2d);
  run.t_detect = er.seconds * 1000;
  summary["command"] = er.command;
  // The program's CSV stays as it wrote it (a copy when it wrote elsewhere): re-printing
  // would change its numbers' text.
  std::error_code ec;
  if (!std::filesystem::equivalent(er.results_csv, o.out, ec))
    std::filesystem::copy_file(er.results_csv, o.out, std::filesystem::copy_options::overwrite_existing);
  run.results_written = true;
  const ExternalImageTimes times = ExternalTimes(run.estimates, reader, o.split, er.seconds);
  run.image_times = times.seconds;
  summary["time_source"] = times.from_results ? "the results' time column" : "the program's wall time / images";
}

// The detector made and trained on the dataset's models (the reference one on its GT).
std::unique_ptr<Detector> TrainedDetector(const DetectDatasetOptions& o, const DetectorInfo& info,
                                          const std::string& params_text, const BopReader& reader, DetectRun& run) {
  std::unique_ptr<Detector> detector;
  if (info.kind == DetectorInfo::Kind::kReference) {
    auto oracle = std::make_shared<GroundTruthOracle>(GroundTruthOracle::FromBop(reader, o.split));
    detector = MakeReferenceDetector(o.detector, params_text, oracle);
    std::fprintf(stderr, "note: detector '%s' is a %s: it reads the dataset's ground truth\n", o.detector.c_str(),
                 kReferenceNote);
  } else {
    detector = MakeDetector(o.detector, params_text);
  }
  ModelLibrary lib = LibraryFromBop(reader);
  TrainingRenderOptions topt;
  topt.intrinsics = reader.Camera().intrinsics;
  topt.threads = o.threads;
  TrainingRenderer trainer(lib, topt);
  const double t0 = NowMs();
  detector->Train(lib, trainer);
  run.t_train = NowMs() - t0;
  return detector;
}

void DetectScenes(const Detector& detector, const DetectDatasetOptions& o, const BopReader& reader,
                  const std::vector<int>& scene_ids, DetectRun& run) {
  long total = 0;
  for (int s : scene_ids) total += static_cast<long>(reader.LoadScene(o.split, s).images.size());
  Progress bar("detect", total);
  for (int s : scene_ids) {
    const BopScene scene = reader.LoadScene(o.split, s);
    std::vector<Capture> captures;
    for (int im_id : scene.ImIds()) captures.push_back(Capture::FromBop(reader, scene, im_id));
    const double t0 = NowMs();
    const std::vector<TimedDetections> dets = DetectAll(detector, captures, o.threads);
    run.t_detect += NowMs() - t0;
    for (std::size_t k = 0; k < captures.size(); ++k) {
      AppendPoseEstimates(captures[k], dets[k].detections, dets[k].time_s, run.estimates);
      AppendDetections2d(captures[k], dets[k].detections, dets[k].time_s, run.boxes);
      run.image_times.push_back(dets[k].time_s);
      run.stopped_at_budget |= dets[k].detections.stopped_at_budget;
    }
    bar.Tick(static_cast<long>(captures.size()));
  }
  bar.Done();
}

}  // namespace

DetectDatasetResult DetectDataset(const DetectDatasetOptions& o) {
  const DetectorInfo& info = FindDetector(o.detector);
  const std::string params_text = ReadParamsFile(o.params_file);
  const DetectorParams params = ParseDetectorParams(o.detector, params_text);
  BopReader reader(o.dataset);
  const std::vector<int> scene_ids = reader.Scenes(o.split);
  if (scene_ids.empty()) {
    throw std::runtime_error(o.dataset.string() + ": split '" + o.split + "' has no complete scene");
  }
  if (o.out.has_parent_path()) std::filesystem::create_directories(o.out.parent_path());
  const std::filesystem::path out_2d = Detections2dPathFor(o.out);
  DetectRun run;
  const double t_start = NowMs();
  nlohmann::json summary;
  if (info.kind == DetectorInfo::Kind::kExternal) {
    RunExternal(params, o, reader, run, summary);
  } else {
    const std::unique_ptr<Detector> detector = TrainedDetector(o, info, params_text, reader, run);
    DetectScenes(*detector, o, reader, scene_ids, run);
  }
  if (!run.results_written) WritePoseResults(run.estimates, o.out);
  if (!run.boxes.empty()) WriteDetections2d(run.boxes, out_2d);
  const double wall_s = (NowMs() - t_start) / 1000;
  const TimingSummary ts = Summarize(run.image_times);
  summary["detector"] = o.detector;
  summary["description"] = info.description;
  if (info.kind == DetectorInfo::Kind::kReference) summary["note"] = kReferenceNote;
  summary["params"] = nlohmann::json::parse(params.CanonicalJson());
  summary["dataset"] = std::filesystem::absolute(o.dataset).string();
  summary["split"] = o.split;
  summary["results"] = o.out.string();
  if (!run.boxes.empty()) summary["detections_2d"] = out_2d.string();
  summary["estimates"] = run.estimates.size();
  summary["boxes"] = run.boxes.size();
  summary["images"] = run.image_times.size();
  summary["time_per_image_s"] = run.image_times;
  summary["median_time_per_image_s"] = ts.median_ms;  // seconds (values are seconds)
  summary["stopped_at_budget"] = run.stopped_at_budget;
  summary["time_s"] = {{"train", run.t_train / 1000}, {"detect", run.t_detect / 1000}, {"wall", wall_s}};
  WriteJsonAtomic(o.out.string() + ".detect.json", summary);
  DetectDatasetResult r;
  r.summary = summary;
  r.reference = info.kind == DetectorInfo::Kind::kReference;
  r.estimates = run.estimates.size();
  r.boxes = run.boxes.size();
  r.images = run.image_times.size();
  r.median_time_per_image_s = ts.median_ms;
  r.train_s = run.t_train / 1000;
  r.detect_s = run.t_detect / 1000;
  return r;
}

}  // namespace testbed
