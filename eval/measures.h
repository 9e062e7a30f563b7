#pragma once
// The papers' measures (EVAL.md section 5) beside BOP19 AR, in two layers:
//   1. pure functions (box IoU, greedy matching, precision / recall curve and its area,
//      the guess score of paper 003, success and recognition criteria, median, bins);
//   2. ComputeMeasures: per image of a BOP split, errors of results to ground truth, the
//      matching above, pooled into MeasureScores with breakdowns.
// FormatScoresJson joins MeasureScores and Bop19Scores into SCORES.json text (DESIGN.md
// names), and RegressionsAgainstBaseline is the `eval --baseline` gate.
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
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "eval/bop_scoring.h"
#include "eval/results_io.h"
#include "sim/bop_dataset.h"

namespace testbed {

// ------------------------------------------------------------------ pure functions

// IoU of boxes [x, y, w, h] read as pixel extents [x, x + w) x [y, y + h); 0 when the
// union is empty.
double BoxIoU(const std::array<double, 4>& a, const std::array<double, 4>& b);
// A BOP box (w = xmax - xmin, [-1, -1, -1, -1] = nothing visible) as a pixel extent
// (w + 1, h + 1); nullopt when nothing is visible.
std::optional<std::array<double, 4>> BopBoxExtent(const std::array<int, 4>& bop_box);

// Greedy one-to-one matching (BOP / PASCAL): estimates in decreasing score (stable on
// ties); each takes the unmatched GT with the lowest error that passes the threshold
// (error < threshold, or <= with `inclusive`). errors[e][g]; returns per estimate the GT
// index or -1.
std::vector<int> GreedyMatch(const std::vector<double>& scores,
                             const std::vector<std::vector<double>>& errors, double threshold,
                             bool inclusive = false);

struct PrPoint {
  double score = 0;      // the estimate that adds this point
  double recall = 0;
  double precision = 0;
};
// Outcomes (score, correct) of every counted estimate; `positives` = number of GTs.
// Sorted by decreasing score (stable); one point per estimate.
std::vector<PrPoint> PrecisionRecallCurve(std::vector<std::pair<double, bool>> outcomes, int positives);
// All-point interpolated average precision: sum over recall steps of the maximum
// precision at that recall or beyond. 0 for an empty curve.
double AreaUnderPr(const std::vector<PrPoint>& curve);

// Paper 003's guess score u for one image.
double GuessScore(bool image_has_objects, bool guessed, bool guessed_object_present,
                  double e_t_m, double e_a_rad, double t_max_m = 0.03,
                  double a_max_rad = 3.14159265358979323846 / 9);
// Rotation (radians) and translation (metres) errors under the symmetry S (obj_from_obj)
// that minimises (e_t / t_scale)^2 + (e_a / a_scale)^2.
struct RtError {
  double rot_rad = 0, trans_m = 0;
};
RtError MinSymmetryRtError(const Eigen::Isometry3d& est_cam_from_obj,
                           const Eigen::Isometry3d& gt_cam_from_obj,
                           const std::vector<Eigen::Isometry3d>& symmetries, double t_scale_m,
                           double a_scale_rad);

// Segmentation confusion (paper 004). Each GT item present in the image is matched to at
// most one segment and vice versa: candidate pairs with cost <= max_cost (distance in
// metres between world positions, or 1 - IoU of masks) are taken greedily in increasing
// cost (ties: lower GT index, then lower segment index). TP = matched items ("present and
// segmented"), FN = unmatched items ("present, not segmented"), FP = unmatched segments
// ("segment with no item"); accuracy = TP / (TP + FN + FP), 1 when all three are 0 (no
// item, no segment). Counts add over images (operator+=), accuracy then recomputed.
struct SegmentationConfusion {
  int tp = 0, fn = 0, fp = 0;
  double Accuracy() const { return tp + fn + fp > 0 ? double(tp) / (tp + fn + fp) : 1.0; }
  SegmentationConfusion& operator+=(const SegmentationConfusion& o) {
    tp += o.tp, fn += o.fn, fp += o.fp;
    return *this;
  }
};
// cost[g][s]: GT item g vs segment s. Also returns per GT the segment index or -1.
SegmentationConfusion ConfusionFromCosts(const std::vector<std::vector<double>>& cost,
                                         int num_segments, double max_cost,
                                         std::vector<int>* gt_to_segment = nullptr);
// Segments given by world positions (e.g. centroids), matched to GT item positions (object
// origins in the world) within max_distance_m (inclusive).
SegmentationConfusion SegmentationFromPositions(const std::vector<Eigen::Vector3d>& gt_items,
                                                const std::vector<Eigen::Vector3d>& segments,
                                                double max_distance_m,
                                                std::vector<int>* gt_to_segment = nullptr);
// Masks as row-major 0 / non-zero pixel arrays of one image size; a pair matches when IoU
// >= min_iou (default 0.5, PASCAL). Throws std::invalid_argument on differing sizes.
using PixelMask = std::vector<unsigned char>;
double MaskIoU(const PixelMask& a, const PixelMask& b);
SegmentationConfusion SegmentationFromMasks(const std::vector<PixelMask>& gt_items,
                                            const std::vector<PixelMask>& segments,
                                            double min_iou = 0.5,
                                            std::vector<int>* gt_to_segment = nullptr);

// Classification accuracy (paper 004) over (true class, predicted class) pairs, e.g. of
// the segments matched to an item (end to end: unmatched items are the segmentation's FN,
// not counted here). Per class: correct / samples of that true class; mean = unweighted
// mean over the classes that have samples; overall = correct / samples (0 without samples).
// confusion[true][predicted] = count.
struct ClassificationScores {
  struct PerClass {
    int samples = 0, correct = 0;
    double accuracy = 0;
  };
  std::map<int, PerClass> per_class;
  std::map<int, std::map<int, int>> confusion;
  int samples = 0, correct = 0;
  double mean_class_accuracy = 0, overall_accuracy = 0;
};
ClassificationScores ClassificationAccuracy(const std::vector<std::pair<int, int>>& true_predicted);

// Recall / precision vs time budget (paper 000: an anytime detector stopped at 1 / fps).
// Per image: the detections it reports, each with the time (seconds since the image's
// processing started) at which it became available and whether it is correct, and the
// number of positives (GT objects). At budget b the detections with time_s <= b count:
// recall(b) = their correct ones / all positives, precision(b) = correct / counted (0 when
// none counted). One point per budget, in the order given.
struct TimedImage {
  int positives = 0;
  std::vector<std::pair<double, bool>> detections;  // (time_s, correct)
};
struct BudgetPoint {
  double budget_s = 0;
  int detections = 0, correct = 0;
  double recall = 0, precision = 0;
};
std::vector<BudgetPoint> RecallPrecisionVsBudget(const std::vector<TimedImage>& images,
                                                 const std::vector<double>& budgets_s);

// Frames between correct detections over a video (paper 000): for consecutive frames i < j
// with a correct detection, gap = j - i - 1 frames without one (0 = back to back).
// histogram[gap] = count; frames before the first and after the last correct frame are
// reported apart (leading / trailing), not as gaps. A video without a correct frame has no
// gaps and leading = frames.
struct FrameGapHistogram {
  std::map<int, int> histogram;
  int correct_frames = 0, leading = 0, trailing = 0, max_gap = 0;
  double mean_gap = 0;  // 0 without gaps
};
FrameGapHistogram FramesBetweenCorrect(const std::vector<bool>& frame_correct);

// Median; 0 for an empty list.
double Median(std::vector<double> values);
// Index i with edges[i] <= v < edges[i + 1]; -1 outside.
int BinIndex(const std::vector<double>& edges, double v);

// -------------------------------------------------------------------- orchestration

struct MeasureOptions {
  double add_threshold = 0.1;       // x diameter
  double iou_threshold = 0.5;       // PASCAL
  double recognition_rot_deg = 7.5, recognition_trans_m = 0.005;
  double success_trans_m = 0.03, success_rot_deg = 20;
  std::string targets_file = "test_targets_bop19.json";
  double targets_visib_min = 0.1;   // when the targets file is absent
  std::vector<double> visib_bin_edges = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0000001};
  std::vector<double> distance_bin_edges = {0.0, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 1e9};  // m
  // Paper 000's clutter of the GT's image (scene_stats.json frames[].clutter), [min, max):
  // 0-10 %, ..., 60-70 %, >70 %.
  std::vector<double> clutter_bin_edges = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 1e9};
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
  GuessStats guess_stats;  // paper 003's one guess per image
  std::optional<double> detection_rate, fppi;  // with 2D boxes only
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
};

// `boxes` null: no 2D results (detection_rate / fppi absent). Throws like ScoreBop19.
MeasureScores ComputeMeasures(const BopReader& reader, const std::string& split,
                              const std::vector<PoseEstimate>& estimates,
                              const std::vector<Detection2d>* boxes,
                              const MeasureOptions& options = {});

// SCORES.json text: BOP keys (bop19_average_recall, _vsd (absent with has_vsd false),
// _mssd, _mspd), the measures above, `images`, `counts`, `pr_curve` [{recall, precision,
// score}] and `fppi_curve` [{fppi, detection_rate, score}] (at most 200 points each),
// `guess_stats` {images, no_guess, no_guess_with_objects, successes, failures,
// ignored_only, confusions, success_mean_trans_error_m, success_mean_rot_error_deg,
// failure_mean_trans_error_m, failure_mean_rot_error_deg (the four means absent when
// their class is empty), guesses_by_object {"ID": n}, confusions_by_object {"ID": n}},
// `breakdowns` {object: {"ID": ...}, visibility: {"0.3-0.4": ...}, distance:
// {"0.75-1.00 m": ...}, clutter: {"0-10 %": ..., ">70 %": ...} (non-empty bins; absent
// without clutter data), knobs: {KNOB: {VALUE: ...}}}, each group with gts, correct,
// recall (and BOP ARs for object / visibility). Keys sorted, 2-space indent.
std::string FormatScoresJson(const Bop19Scores& bop, const MeasureScores& m);

// The regression gate. Quality scores (higher is better: every bop19_* key, recall,
// precision, auc, detection_rate, recognition_rate, success_rate, guess_score,
// segmentation_accuracy, classification_accuracy) fail when score < baseline - tolerance;
// fppi (lower is better) fails when score > baseline + tolerance. Only top-level keys
// present in both are compared; time and counts are not gated. Returns one line per
// failure ("recall 0.7000 < baseline 0.9000 - 0.0200"). Throws std::invalid_argument on
// malformed JSON naming `baseline_name`.
std::vector<std::string> RegressionsAgainstBaseline(const std::string& scores_json,
                                                    const std::string& baseline_json,
                                                    double tolerance,
                                                    const std::string& baseline_name = "baseline");

}  // namespace testbed
