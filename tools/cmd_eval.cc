// testbed eval --dataset DIR --results R.csv --out SCORES.json: BOP19 AR and the papers'
// measures of a results file against a BOP dataset's ground truth, with breakdowns; the
// regression gate (--baseline) exits 3 when a score drops.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "eval/bop_scoring.h"
#include "eval/measures.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"
#include "tools/cli_common.h"
#include "tools/loop/run_identity.h"
#include "tools/commands.h"
#include "tools/loop/detect_common.h"
#include "eval/score_registry.h"

namespace testbed {
namespace {


// The gated scores of the registry, for the help text.
std::string GatedList() {
  std::string list;
  for (const std::string& k : GatedScoreKeys()) list += (list.empty() ? "" : ", ") + k;
  return list;
}

}  // namespace

int RunEval(int argc, char** argv) {
  CLI::App app{
      "Score BOP pose results (and BOP 2D detections, when given or found beside the CSV as "
      "R.json) against a BOP dataset. Writes SCORES.json: bop19_average_recall (+ _vsd, _mssd, "
      "_mspd), recall / precision / auc (pose correct if ADD(-S) < 0.1 diameter), "
      "recognition_rate (7.5 deg / 5 mm), success_rate and guess_score (one guess per image, "
      "3 cm / 20 deg), detection_rate and fppi (2D boxes, IoU >= 0.5 vs bbox_visib; only "
      "with 2D results), segmentation_accuracy and classification_accuracy (paper 004; only "
      "when the 2D detections carry masks: IoU >= 0.5 vs GT mask_visib), time_per_image_s "
      "(median), images, pr_curve, breakdowns by object, visibility, distance, clutter (per "
      "image, from SPLIT/SCENE/scene_stats.json) and generator knobs. A measure that does not apply is "
      "absent. An empty results file (0 bytes) counts as no estimates.\n\n"
      "Regression gate: with --baseline B.json, every gated score present in both files is "
      "compared (" + GatedList() + "): a score where higher is better fails when below "
      "baseline - tolerance, one where lower is better (fppi) when above baseline + "
      "tolerance; times and counts are not gated. Exit codes: 0 "
      "ok, 2 bad input (one line naming file:line), 3 a score dropped (each printed).",
      "testbed eval"};
  std::string dataset_dir, results_file, out_file, baseline_file, boxes_file, split = "test";
  double tolerance = 0.02;
  bool no_vsd = false;
  int threads = 0;
  app.add_option("--dataset", dataset_dir, "BOP dataset folder")->required();
  app.add_option("--results", results_file, "BOP pose results CSV")->required();
  app.add_option("--out", out_file, "SCORES.json to write")->required();
  app.add_option("--detections-2d", boxes_file, "BOP 2D detections JSON (default: R.json if present)");
  app.add_option("--baseline", baseline_file, "SCORES.json of a baseline run (gate)");
  app.add_option("--tolerance", tolerance, "allowed drop below the baseline")->check(CLI::Range(0.0, 1e9));
  app.add_flag("--no-vsd", no_vsd, "skip VSD (faster; AR = mean of MSSD and MSPD)");
  app.add_option("--split", split, "split folder to score");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  BopReader reader(dataset_dir);
  std::vector<PoseEstimate> estimates;
  {
    const std::string text = ReadTextFile(results_file);
    if (text.find_first_not_of(" \t\r\n") != std::string::npos)
      estimates = ParsePoseResults(text, results_file);
  }
  std::vector<Detection2d> boxes;
  bool have_boxes = false;
  std::filesystem::path bpath = boxes_file.empty() ? Detections2dPathFor(results_file)
                                                   : std::filesystem::path(boxes_file);
  if (!boxes_file.empty() || std::filesystem::exists(bpath)) {
    boxes = ReadDetections2d(bpath);
    have_boxes = true;
  }
  std::string baseline_text;
  if (!baseline_file.empty()) baseline_text = ReadTextFile(baseline_file);  // fail before scoring

  Bop19Options bopt;
  bopt.compute_vsd = !no_vsd;
  bopt.threads = threads;
  const Bop19Scores bop = ScoreBop19(reader, split, estimates, bopt);
  const MeasureScores m = ComputeMeasures(reader, split, estimates, have_boxes ? &boxes : nullptr);
  const std::string scores_text = FormatScoresJson(bop, m);
  nlohmann::json scores = nlohmann::json::parse(scores_text);
  scores["results"] = results_file;
  scores["dataset"] = std::filesystem::absolute(dataset_dir).string();
  if (const auto identity = ReadRunIdentity(dataset_dir)) scores["dataset_identity"] = *identity;
  WriteJsonAtomic(out_file, scores);

  std::printf("%s\n", bop.BriefReport().c_str());
  std::printf("recall %.4f precision %.4f auc %.4f recognition %.4f success %.4f guess %.4f",
              m.recall, m.precision, m.auc, m.recognition_rate, m.success_rate, m.guess_score);
  if (m.detection_rate) std::printf(" detection_rate %.4f fppi %.4f", *m.detection_rate, *m.fppi);
  if (m.time_per_image_s) std::printf(" time/image %.4f s", *m.time_per_image_s);
  std::printf(" | %d images -> %s\n", m.images, out_file.c_str());

  if (!baseline_file.empty()) {
    const std::vector<std::string> drops =
        RegressionsAgainstBaseline(scores.dump(), baseline_text, tolerance, baseline_file);
    if (!drops.empty()) {
      for (const std::string& d : drops) std::fprintf(stderr, "regression: %s\n", d.c_str());
      std::fprintf(stderr, "testbed eval: %zu score(s) below baseline %s (tolerance %g)\n",
                   drops.size(), baseline_file.c_str(), tolerance);
      return 3;
    }
    std::printf("baseline %s: no score dropped by more than %g\n", baseline_file.c_str(), tolerance);
  }
  return 0;
}

}  // namespace testbed
