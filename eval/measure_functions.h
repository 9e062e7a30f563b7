#pragma once
// The papers' pure measures (EVAL.md section 5), beside BOP19 AR: box IoU, greedy
// matching, the precision / recall curve and its area, the guess score of paper 003,
// success and recognition errors, segmentation and classification confusion (paper 004),
// recall vs time budget and frames between detections (paper 000), median and bins. No
// file, no dataset: eval/dataset_scoring.h applies them to a BOP split.
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace testbed {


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

}  // namespace testbed
