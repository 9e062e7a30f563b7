// testbed detect --detector D --dataset DIR --out R.csv: run a detector over every image
// of a BOP split and write BOP results (R.csv; R.json with 2D boxes when the detector
// gives boxes; R.detect.json with the run's summary).
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "detectors/detector.h"
#include "detectors/external.h"
#include "detectors/run_detector.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/detect_common.h"
#include "tools/progress.h"
#include "tools/timing.h"

namespace testbed {

int RunDetect(int argc, char** argv) {
  std::string detectors_list;
  for (const DetectorInfo& d : RegisteredDetectors())
    detectors_list += "\n  " + d.name + ": " + d.description + "\n" + DescribeParams(d.params);
  CLI::App app{"Run a detector over every image of a BOP dataset split and write BOP results: "
               "the pose CSV (--out; BOP names it METHOD_DATASET-SPLIT.csv), the 2D detections "
               "JSON beside it (same name, .json) when the detector gives boxes, and "
               "OUT.detect.json (detector, params, times). Captures hold rgb, depth, K and "
               "world_from_cam only; the gt-perturbed reference (not a pipeline) alone reads "
               "the dataset's ground truth. 'external' runs a program once over the dataset "
               "and reads the results it writes.\n\nDetectors and their --params keys:" +
                   detectors_list,
               "testbed detect"};
  std::string detector_name, dataset_dir, out_csv, params_file, split = "test";
  int threads = 0;
  app.add_option("--detector", detector_name, "detector name (see above)")->required();
  app.add_option("--dataset", dataset_dir, "BOP dataset folder")->required();
  app.add_option("--out", out_csv, "pose results CSV to write")->required();
  app.add_option("--params", params_file, "JSON file with the detector's parameters");
  app.add_option("--split", split, "split folder to run on");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  const DetectorInfo& info = FindDetector(detector_name);
  const std::string params_text = ReadParamsFile(params_file);
  const DetectorParams params = ParseDetectorParams(detector_name, params_text);
  BopReader reader(dataset_dir);
  const std::vector<int> scene_ids = reader.Scenes(split);
  if (scene_ids.empty()) {
    throw std::runtime_error(dataset_dir + ": split '" + split + "' has no complete scene");
  }
  const std::filesystem::path out = out_csv;
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  const std::filesystem::path out_2d = Detections2dPathFor(out);

  std::vector<PoseEstimate> estimates;
  std::vector<Detection2d> boxes;
  std::vector<double> image_times;
  double t_train = 0, t_detect = 0;
  bool stopped_at_budget = false;
  const double t_start = NowMs();
  nlohmann::json summary;

  if (info.kind == DetectorInfo::Kind::kExternal) {
    const ExternalRun run = RunExternalDetector(params, dataset_dir, split, out);
    estimates = ReadPoseResults(run.results_csv);
    if (run.detections_2d) boxes = ReadDetections2d(*run.detections_2d);
    t_detect = run.seconds * 1000;
    summary["command"] = run.command;
    long n = 0;
    for (int s : scene_ids) n += static_cast<long>(reader.LoadScene(split, s).images.size());
    image_times.assign(static_cast<std::size_t>(n), run.seconds / std::max(1L, n));  // mean only
  } else {
    std::shared_ptr<GroundTruthOracle> oracle;
    std::unique_ptr<Detector> detector;
    if (info.kind == DetectorInfo::Kind::kReference) {
      oracle = std::make_shared<GroundTruthOracle>(GroundTruthOracle::FromBop(reader, split));
      detector = MakeReferenceDetector(detector_name, params_text, oracle);
      std::fprintf(stderr, "note: detector '%s' is a %s: it reads the dataset's ground truth\n",
                   detector_name.c_str(), kReferenceNote);
    } else {
      detector = MakeDetector(detector_name, params_text);
    }
    ModelLibrary lib = LibraryFromBop(reader);
    TrainingRenderOptions topt;
    topt.intrinsics = reader.Camera().intrinsics;
    topt.threads = threads;
    TrainingRenderer trainer(lib, topt);
    double t0 = NowMs();
    detector->Train(lib, trainer);
    t_train = NowMs() - t0;

    long total = 0;
    for (int s : scene_ids) total += static_cast<long>(reader.LoadScene(split, s).images.size());
    Progress bar("detect", total);
    for (int s : scene_ids) {
      const BopScene scene = reader.LoadScene(split, s);
      std::vector<Capture> captures;
      for (int im_id : scene.ImIds()) captures.push_back(Capture::FromBop(reader, scene, im_id));
      t0 = NowMs();
      const std::vector<TimedDetections> dets = DetectAll(*detector, captures, threads);
      t_detect += NowMs() - t0;
      for (std::size_t k = 0; k < captures.size(); ++k) {
        AppendPoseEstimates(captures[k], dets[k].detections, dets[k].time_s, estimates);
        AppendDetections2d(captures[k], dets[k].detections, dets[k].time_s, boxes);
        image_times.push_back(dets[k].time_s);
        stopped_at_budget |= dets[k].detections.stopped_at_budget;
      }
      bar.Tick(static_cast<long>(captures.size()));
    }
    bar.Done();
  }

  WritePoseResults(estimates, out);
  if (!boxes.empty()) WriteDetections2d(boxes, out_2d);
  const double wall_s = (NowMs() - t_start) / 1000;
  const TimingSummary ts = Summarize(image_times);
  summary["detector"] = detector_name;
  summary["description"] = info.description;
  if (info.kind == DetectorInfo::Kind::kReference) summary["note"] = kReferenceNote;
  summary["params"] = nlohmann::json::parse(params.CanonicalJson());
  summary["dataset"] = std::filesystem::absolute(dataset_dir).string();
  summary["split"] = split;
  summary["results"] = out.string();
  if (!boxes.empty()) summary["detections_2d"] = out_2d.string();
  summary["estimates"] = estimates.size();
  summary["boxes"] = boxes.size();
  summary["images"] = image_times.size();
  summary["time_per_image_s"] = image_times;
  summary["median_time_per_image_s"] = ts.median_ms;  // seconds (values are seconds)
  summary["stopped_at_budget"] = stopped_at_budget;
  summary["time_s"] = {{"train", t_train / 1000}, {"detect", t_detect / 1000}, {"wall", wall_s}};
  WriteJsonAtomic(out.string() + ".detect.json", summary);
  std::printf("%s: %zu estimates%s over %zu images of %s/%s by %s%s; median %.4f s per image, "
              "train %.2f s, detect %.2f s\n",
              out.c_str(), estimates.size(),
              boxes.empty() ? "" : (", " + std::to_string(boxes.size()) + " 2D boxes").c_str(),
              image_times.size(), dataset_dir.c_str(), split.c_str(), detector_name.c_str(),
              info.kind == DetectorInfo::Kind::kReference ? " (reference, not a pipeline)" : "",
              ts.median_ms, t_train / 1000, t_detect / 1000);
  return 0;
}

}  // namespace testbed
