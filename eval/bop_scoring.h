#pragma once
// BOP19 Average Recall (EVAL.md section 4; bop_toolkit scripts/eval_bop19_pose.py,
// eval_calc_errors.py, eval_calc_scores.py, pose_matching.py, score.py).
//
// What ScoreBop19 does, as the toolkit does it (localization mode, n_top = -1,
// visib_gt_min = -1):
//   1. Targets: test_targets_bop19.json of the dataset; when absent, computed from
//      scene_gt_info (per image and object, inst_count = #GTs with visib_fract >= 0.1).
//   2. Per target (image, object): the top inst_count estimates by score (stable on ties,
//      file order); estimates of objects that are not targets of their image are ignored.
//   3. Errors of each kept estimate to every GT of its object in its image: VSD (taus
//      0.05..0.5, delta 15 mm; 1 for every tau if the projected bounding spheres do not
//      overlap), MSSD / diameter (inf if the centres are a diameter or more apart),
//      MSPD x 640 / image width.
//   4. Valid GTs: the inst_count most visible GTs of each target object (sorted by
//      visib_fract, stable).
//   5. Per threshold: greedy matching in decreasing score; an estimate takes the
//      unmatched valid GT with the lowest error strictly below the threshold.
//   6. Recall = matched valid GTs / valid GTs, pooled over the dataset; AR_VSD = mean over
//      10 taus x 10 thresholds (0.05..0.5), AR_MSSD over 0.05..0.5, AR_MSPD over 5..50 px;
//      AR = mean of the three.
// Submitting the ground truth gives 1.0.
//
// Models come from the dataset (models/obj_*.ply in mm, models_info.json with its
// symmetries), so any BOP dataset works. Images are scored in parallel (TBB, one depth
// renderer per thread); per-image results are merged in image order, so scores do not
// depend on the thread count.
//
//   BopReader reader(dataset_dir);
//   Bop19Scores s = ScoreBop19(reader, "test", ReadPoseResults("r.csv"));
//   std::cout << s.BriefReport();
#include <map>
#include <string>
#include <vector>

#include "eval/pose_error.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"

namespace testbed {

struct Bop19Options {
  VsdOptions vsd;  // delta 15 mm, taus 0.05..0.5, normalised by the diameter, step cost
  // Thresholds of correctness (np.arange(0.05, 0.51, 0.05) and np.arange(5, 51, 5)).
  std::vector<double> vsd_thresholds = Steps(0.05, 0.05, 10);
  std::vector<double> mssd_thresholds = Steps(0.05, 0.05, 10);  // x diameter
  std::vector<double> mspd_thresholds = Steps(5, 5, 10);        // px at width 640
  double max_sym_disc_step = 0.01;
  bool compute_vsd = true;  // false: VSD skipped (AR then averages MSSD and MSPD only)
  std::string targets_file = "test_targets_bop19.json";
  double targets_visib_min = 0.1;  // when computing targets without a targets file
  // The scenes scored (empty: every complete scene of the split); the targets of other
  // scenes are left out (a closed loop that ran on part of a dataset).
  std::vector<int> scenes;
  int threads = 0;                 // 0 = all cores
  // Bins of GT visib_fract for the breakdown: [edges[i], edges[i+1]).
  std::vector<double> visib_bin_edges = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0000001};

  static std::vector<double> Steps(double start, double step, int n);
  // Returns false and names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

// Average recalls of one group of valid GTs (the whole dataset, one object, one bin).
struct RecallSummary {
  int targets = 0;  // valid GTs
  double ar = 0, ar_vsd = 0, ar_mssd = 0, ar_mspd = 0;
};

struct VisibBinRecall {
  double visib_min = 0, visib_max = 0;  // [min, max)
  RecallSummary recall;
};

struct Bop19Scores {
  double bop19_average_recall = 0;
  double bop19_average_recall_vsd = 0;   // 0 and has_vsd false when not computed
  double bop19_average_recall_mssd = 0;
  double bop19_average_recall_mspd = 0;
  bool has_vsd = true;
  // Recall per setting: vsd [tau][threshold] flattened tau-major, mssd and mspd per threshold.
  std::vector<double> recalls_vsd, recalls_mssd, recalls_mspd;
  std::map<int, RecallSummary> per_object;  // every obj_id of models_info (0 targets: ARs 0)
  std::vector<VisibBinRecall> per_visib_bin;

  int images = 0;            // images with targets
  int targets = 0;           // valid GTs (= sum of inst_count)
  int gts = 0;               // all GTs in the target images
  int estimates_total = 0;   // estimates given
  int estimates_used = 0;    // kept (top inst_count per target)
  int error_pairs = 0;       // (estimate, GT) pairs whose errors were computed
  // BOP's bop19_average_time_per_image: mean over images of the results' time; -1 when
  // any estimate has time < 0 or there are no estimates.
  double average_time_per_image_s = -1;
  double seconds_total = 0;      // wall time of ScoreBop19
  double seconds_rendering = 0;  // summed over threads: depth renders for VSD
  double seconds_work = 0;       // summed over threads: per-image work (errors + renders)

  std::string BriefReport() const;
};

// A model of a BOP dataset (obj_id, models_info entry, mesh in metres) as a library model
// named obj_NNNNNN, category "bop", source its model file (for depth renders).
Model BopDatasetModel(const BopReader& reader, int obj_id, const ModelInfo& info, Mesh mesh);

// Valid GTs of one image (BOP19, visib_gt_min = -1): per target object (obj_id ->
// inst_count) its inst_count most visible GTs (by visib_fract, stable on ties). Per GT of
// img.gts.
std::vector<bool> ValidGtMask(const BopImage& img, const std::map<int, int>& inst_count);

// Throws ResultsError when the results contradict the dataset (times differing within one
// image by more than 1 ms, as check_results_bop19 does), std::runtime_error on dataset
// problems (missing models, a targets file naming a scene the split lacks, no depth for
// VSD), std::invalid_argument on bad options.
Bop19Scores ScoreBop19(const BopReader& reader, const std::string& split,
                       const std::vector<PoseEstimate>& estimates,
                       const Bop19Options& options = {});

}  // namespace testbed
