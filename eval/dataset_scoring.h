#pragma once
// Scoring a BOP split with the papers' measures: ComputeMeasures takes per image of the
// split the errors of the results to the ground truth, matches them (eval/measure_functions.h)
// and pools them into MeasureScores with breakdowns (object, visibility, distance, clutter,
// generator knobs from scene_stats.json). eval/scores_json.h writes them as SCORES.json.
//
// Definitions (ComputeMeasures):
//   valid GT      as in BOP19: per target (image, object) the inst_count most visible GTs
//                 (targets file, or computed with visib_fract >= 0.1); other GTs are
//                 "ignored": an estimate that matches one is neither right nor wrong.
//   pose correct  ADD < 0.1 x diameter, ADD-S for models with symmetries (strictly below).
//   recall        correct valid GTs / valid GTs; estimates matched greedily by decreasing
//                 score, each to the unmatched GT of its object with the lowest error.
//   precision     correct estimates / (correct + unmatched estimates); 0 without estimates.
//   auc           area under the precision-recall curve over the score ranking
//                 (all-point interpolated average precision, PASCAL VOC 2010+).
//   detection_rate, fppi   only with 2D boxes: a box is correct if IoU >= 0.5 with the GT
//                 bbox_visib (as a pixel extent, w + 1) of the same object (PASCAL);
//                 detection_rate = matched valid GTs / valid GTs, fppi = unmatched boxes /
//                 images.
//   recognition_rate  valid GTs matched by an estimate with rotation error <= 7.5 deg and
//                 translation error <= 5 mm (min over symmetries), / valid GTs (paper 002).
//   success_rate  per image one guess (the top-scored estimate): correct if its object has
//                 a valid GT within 3 cm and 20 deg; / images (paper 003).
//   guess_score   mean over images of u (paper 003): 1 if no valid GT and no guess; 0 if the
//                 guessed object has no valid GT, or no guess in a non-empty image; else
//                 1 - min(1, e_t^2 / (3 cm)^2 + e_a^2 / (pi/9)^2) (best GT and symmetry).
//   guess_stats   paper 003's statistics of the one guess per image (the top-scored
//                 estimate, as success_rate; thesis 3.4.2 and 4.3.1). Every image falls in
//                 exactly one class: no guess; success (as success_rate: the guessed
//                 object has a valid GT within 3 cm and 20 deg, any instance); failure (the
//                 guessed object has a valid GT, none within the bounds); ignored_only (the
//                 guessed object has GTs in the image, all ignored, i.e. visib_fract below
//                 the targets' minimum); confusion (the guessed object has no GT in the
//                 image at all: "objects were confused"). Errors of a guess: e_t = |t_est -
//                 t_gt| (metres), e_a = rotation angle of R_est^T R_gt (degrees), under the
//                 symmetry and GT instance that minimise (e_t / 3 cm)^2 + (e_a / 20 deg)^2,
//                 for a success among the instances it succeeds on; means over the
//                 successes and over the failures (thesis: 1.2 cm / 4 deg and 6.9 cm /
//                 2 deg), absent when there are none. no_guess_with_objects = images without
//                 a guess that have a valid GT (false negatives). Per guessed obj_id: guesses
//                 and confusions.
//   time_per_image_s  median over images of the time (options.image_times, else the
//                 results' time column); absent when unknown.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "eval/bop_scoring.h"
#include "eval/measure_functions.h"
#include "eval/place_scoring.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"

namespace testbed {

struct MeasureOptions {
  double add_threshold = 0.1;       // x diameter
  double iou_threshold = 0.5;       // PASCAL
  double recognition_rot_deg = 7.5, recognition_trans_m = 0.005;
  double pose_1cm_rot_deg = 10, pose_1cm_trans_m = 0.01;  // paper 000's 6D bound
  double success_trans_m = 0.03, success_rot_deg = 20;
  std::string targets_file = "test_targets_bop19.json";
  double targets_visib_min = 0.1;   // when the targets file is absent
  std::vector<int> scenes;          // the scenes scored (empty: every complete scene of the split)
  std::vector<double> visib_bin_edges = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0000001};
  std::vector<double> distance_bin_edges = {0.0, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 1e9};  // m
  // Paper 000's clutter of the GT's image (scene_stats.json frames[].clutter), [min, max):
  // 0-10 %, ..., 60-70 %, >70 %.
  std::vector<double> clutter_bin_edges = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 1e9};
  PlaceOptions places;  // paper 001's place localisation (eval/place_scoring.h)
  // A numeric knob with more distinct values than this is binned into knob_bins
  // equal-width bins over [min, max] of its values ("lo-hi"; the last bin closed).
  int knob_max_distinct = 8;
  // Segmentation / classification (paper 004), only when 2D detections carry masks: a
  // detection's mask is a segment, matched to a GT's mask_visib when IoU >= this.
  double segment_min_iou = 0.5;
  int knob_bins = 5;
  // Per (scene_id, im_id) seconds; when empty, times come from the results' time column.
  std::map<std::pair<int, int>, double> image_times;
};

struct GroupRecall {
  int gts = 0;       // valid GTs of the group
  int correct = 0;   // recalled (pose correct)
  double recall = 0;
};
struct BinRecall {
  double min = 0, max = 0;  // [min, max)
  GroupRecall recall;
};
struct KnobBreakdown {
  std::string knob;                     // key of scene_stats.json
  std::map<std::string, GroupRecall> by_value;  // value as text
};

// Paper 003's one-guess-per-image statistics (guess_stats in the definitions above).
// images = no_guess + successes + failures + ignored_only + confusions.
struct GuessStats {
  int images = 0;
  int no_guess = 0, no_guess_with_objects = 0;
  int successes = 0, failures = 0, ignored_only = 0, confusions = 0;
  std::optional<double> success_mean_trans_m, success_mean_rot_deg;  // absent: no success
  std::optional<double> failure_mean_trans_m, failure_mean_rot_deg;  // absent: no failure
  std::map<int, int> guesses_by_object;     // guessed obj_id -> images
  std::map<int, int> confusions_by_object;  // guessed obj_id -> images without a GT of it
};

struct MeasureScores {
  int images = 0;     // images of the split
  int valid_gts = 0;
  int estimates = 0;  // estimates of images of the split
  double recall = 0, precision = 0, auc = 0;
  double recognition_rate = 0, success_rate = 0, guess_score = 0;
  double pose_1cm_10deg_rate = 0;  // valid GTs matched within 10 deg and 1 cm / valid GTs
  GuessStats guess_stats;  // paper 003's one guess per image
  std::optional<double> detection_rate, fppi;  // with 2D boxes only
  // With 2D boxes: boxes matched to a valid GT / (those + unmatched boxes); paper 001's
  // "recognition rate" (a detection names the right object). Absent without boxes.
  std::optional<double> box_precision;
  std::optional<double> time_per_image_s;
  // Only when 2D detections carry segmentation masks (absent otherwise). Per image the
  // masks are matched to the mask_visib of every GT (SegmentationFromMasks, IoU >=
  // segment_min_iou); valid GTs matched = TP, valid GTs unmatched = FN, masks matched to
  // nothing = FP, masks matched to an ignored GT are not counted. classification: (GT
  // obj_id, detection category_id) of the TP pairs.
  std::optional<SegmentationConfusion> segmentation;
  std::optional<ClassificationScores> classification;
  std::vector<PrPoint> pr_curve;
  // Detection rate vs FPPI over the 2D boxes ranked by score (one point per box).
  struct FppiPoint {
    double score = 0, fppi = 0, detection_rate = 0;
  };
  std::vector<FppiPoint> fppi_curve;
  std::map<int, GroupRecall> per_object;
  std::vector<BinRecall> per_visib_bin, per_distance_bin;
  // From the per-scene SPLIT/{scene:06d}/scene_stats.json that `testbed generate` writes
  // (sim/scene_stats.h, tools/cmd_generate.cc): per valid GT, the clutter of its image
  // (frames[im].clutter) binned by clutter_bin_edges; empty when no image has a clutter
  // value. clutter_gts = valid GTs whose image has one (= sum over the bins).
  std::vector<BinRecall> per_clutter_bin;
  int clutter_gts = 0;
  // Recall by knob value. Knobs of a scene: its "objects", "targets", "distractors"
  // counts; each entry of its "knobs" object (numbers, strings, booleans as is; an array of
  // numbers as KEY_mean, e.g. background_mean; any other array as KEY_count, e.g.
  // lights_count); and per image frames[im].camera_elevation_deg. Numeric knobs with many
  // distinct values are binned (MeasureOptions::knob_max_distinct). Also read: a legacy
  // ROOT/scene_stats.json of the form {"SCENE_ID": {"KNOB": value}}. Empty without stats.
  std::vector<KnobBreakdown> per_knob;
  // Paper 001: the place measure by knob value, over the images that show a place (the
  // same knobs and bins as per_knob, with images in place of GTs); empty without places
  // or stats.
  struct PlaceKnobRow {
    int images = 0, matched = 0, localised = 0;
  };
  struct PlaceKnobBreakdown {
    std::string knob;
    std::map<std::string, PlaceKnobRow> by_value;
  };
  std::vector<PlaceKnobBreakdown> place_per_knob;
  // Recall / precision vs time budget (paper 000), only when every image's time is known.
  // BOP results carry one time per image, so an image's estimates all become available at
  // its time: at budget b an image counts only when it finished within b. Budgets: the
  // distinct image-time quantiles k / 20, k = 1..20 (the last one is the slowest image).
  std::vector<BudgetPoint> recall_vs_budget;
  // Frames between correct detections (paper 000) over every scene with at least two
  // images, in im_id order (a video, or a rig's consecutive views): a frame is correct when
  // one of its valid GTs is recalled. Histograms of the scenes are summed; absent when no
  // scene has two images.
  std::optional<FrameGapHistogram> frame_gaps;
  // Paper 001's place localisation (eval/place_scoring.h); absent when no image shows a
  // place (poster prop).
  std::optional<PlaceScores> places;
};

// `boxes` null: no 2D results (detection_rate / fppi absent). Throws like ScoreBop19.
MeasureScores ComputeMeasures(const BopReader& reader, const std::string& split,
                              const std::vector<PoseEstimate>& estimates,
                              const std::vector<Detection2d>* boxes,
                              const MeasureOptions& options = {});

}  // namespace testbed
