#include "eval/measure_functions.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <stdexcept>

#include "eval/pose_error.h"

namespace testbed {

double BoxIoU(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  const double ix = std::max(0.0, std::min(a[0] + a[2], b[0] + b[2]) - std::max(a[0], b[0]));
  const double iy = std::max(0.0, std::min(a[1] + a[3], b[1] + b[3]) - std::max(a[1], b[1]));
  const double inter = ix * iy;
  const double uni = std::max(0.0, a[2]) * std::max(0.0, a[3]) +
                     std::max(0.0, b[2]) * std::max(0.0, b[3]) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

std::optional<std::array<double, 4>> BopBoxExtent(const std::array<int, 4>& b) {
  if (b[2] < 0 || b[3] < 0) return std::nullopt;
  return std::array<double, 4>{double(b[0]), double(b[1]), b[2] + 1.0, b[3] + 1.0};
}

std::vector<int> GreedyMatch(const std::vector<double>& scores,
                             const std::vector<std::vector<double>>& errors, double threshold,
                             bool inclusive) {
  const std::size_t n = scores.size();
  std::vector<int> out(n, -1);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return scores[a] > scores[b]; });
  std::set<int> taken;
  for (std::size_t e : order) {
    int best = -1;
    double best_err = std::numeric_limits<double>::infinity();
    for (std::size_t g = 0; g < errors[e].size(); ++g) {
      const double err = errors[e][g];
      const bool pass = inclusive ? err <= threshold : err < threshold;
      if (!pass || taken.count(static_cast<int>(g))) continue;
      if (best < 0 || err < best_err) {
        best = static_cast<int>(g);
        best_err = err;
      }
    }
    if (best >= 0) {
      out[e] = best;
      taken.insert(best);
    }
  }
  return out;
}

std::vector<PrPoint> PrecisionRecallCurve(std::vector<std::pair<double, bool>> outcomes, int positives) {
  std::stable_sort(outcomes.begin(), outcomes.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<PrPoint> curve;
  int tp = 0, n = 0;
  for (const auto& [score, correct] : outcomes) {
    ++n;
    if (correct) ++tp;
    curve.push_back({score, positives > 0 ? double(tp) / positives : 0.0, double(tp) / n});
  }
  return curve;
}

double AreaUnderPr(const std::vector<PrPoint>& curve) {
  double area = 0, prev_recall = 0;
  for (std::size_t i = 0; i < curve.size(); ++i) {
    if (curve[i].recall <= prev_recall) continue;
    double pmax = 0;
    for (std::size_t j = i; j < curve.size(); ++j) pmax = std::max(pmax, curve[j].precision);
    area += (curve[i].recall - prev_recall) * pmax;
    prev_recall = curve[i].recall;
  }
  return area;
}

double GuessScore(bool image_has_objects, bool guessed, bool guessed_object_present, double e_t_m,
                  double e_a_rad, double t_max_m, double a_max_rad) {
  if (!image_has_objects) return guessed ? 0.0 : 1.0;
  if (!guessed || !guessed_object_present) return 0.0;
  const double c = e_t_m * e_t_m / (t_max_m * t_max_m) + e_a_rad * e_a_rad / (a_max_rad * a_max_rad);
  return 1.0 - std::min(1.0, c);
}

RtError MinSymmetryRtError(const Eigen::Isometry3d& est, const Eigen::Isometry3d& gt,
                           const std::vector<Eigen::Isometry3d>& symmetries, double t_scale,
                           double a_scale) {
  RtError best{RotationError(est, gt), TranslationError(est, gt)};
  auto cost = [&](const RtError& e) {
    return e.trans_m * e.trans_m / (t_scale * t_scale) + e.rot_rad * e.rot_rad / (a_scale * a_scale);
  };
  double best_cost = cost(best);
  for (const Eigen::Isometry3d& s : symmetries) {
    const Eigen::Isometry3d g = gt * s;
    const RtError e{RotationError(est, g), TranslationError(est, g)};
    const double c = cost(e);
    if (c < best_cost) {
      best_cost = c;
      best = e;
    }
  }
  return best;
}

SegmentationConfusion ConfusionFromCosts(const std::vector<std::vector<double>>& cost,
                                         int num_segments, double max_cost,
                                         std::vector<int>* gt_to_segment) {
  struct Pair {
    double c;
    int g, s;
  };
  std::vector<Pair> pairs;
  for (std::size_t g = 0; g < cost.size(); ++g)
    for (int sg = 0; sg < num_segments && sg < static_cast<int>(cost[g].size()); ++sg)
      if (cost[g][sg] <= max_cost) pairs.push_back({cost[g][sg], static_cast<int>(g), sg});
  std::stable_sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    if (a.c != b.c) return a.c < b.c;
    if (a.g != b.g) return a.g < b.g;
    return a.s < b.s;
  });
  std::vector<int> g2s(cost.size(), -1);
  std::vector<bool> seg_taken(std::max(0, num_segments), false);
  SegmentationConfusion out;
  for (const Pair& p : pairs) {
    if (g2s[p.g] >= 0 || seg_taken[p.s]) continue;
    g2s[p.g] = p.s;
    seg_taken[p.s] = true;
    ++out.tp;
  }
  out.fn = static_cast<int>(cost.size()) - out.tp;
  out.fp = std::max(0, num_segments) - out.tp;
  if (gt_to_segment) *gt_to_segment = g2s;
  return out;
}

SegmentationConfusion SegmentationFromPositions(const std::vector<Eigen::Vector3d>& gt_items,
                                                const std::vector<Eigen::Vector3d>& segments,
                                                double max_distance_m,
                                                std::vector<int>* gt_to_segment) {
  std::vector<std::vector<double>> cost(gt_items.size());
  for (std::size_t g = 0; g < gt_items.size(); ++g)
    for (const Eigen::Vector3d& sp : segments) cost[g].push_back((gt_items[g] - sp).norm());
  return ConfusionFromCosts(cost, static_cast<int>(segments.size()), max_distance_m, gt_to_segment);
}

double MaskIoU(const PixelMask& a, const PixelMask& b) {
  if (a.size() != b.size())
    throw std::invalid_argument("MaskIoU: masks of " + std::to_string(a.size()) + " and " +
                                std::to_string(b.size()) + " pixels");
  long inter = 0, uni = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool x = a[i] != 0, y = b[i] != 0;
    inter += x && y;
    uni += x || y;
  }
  return uni > 0 ? double(inter) / uni : 0.0;
}

SegmentationConfusion SegmentationFromMasks(const std::vector<PixelMask>& gt_items,
                                            const std::vector<PixelMask>& segments, double min_iou,
                                            std::vector<int>* gt_to_segment) {
  std::vector<std::vector<double>> cost(gt_items.size());
  for (std::size_t g = 0; g < gt_items.size(); ++g)
    for (const PixelMask& m : segments) cost[g].push_back(1.0 - MaskIoU(gt_items[g], m));
  // 1 - IoU <= 1 - min_iou, with a little slack for the subtraction's rounding.
  return ConfusionFromCosts(cost, static_cast<int>(segments.size()), 1.0 - min_iou + 1e-12,
                            gt_to_segment);
}

ClassificationScores ClassificationAccuracy(const std::vector<std::pair<int, int>>& tp) {
  ClassificationScores out;
  for (const auto& [t, p] : tp) {
    ClassificationScores::PerClass& c = out.per_class[t];
    ++c.samples;
    ++out.samples;
    if (t == p) {
      ++c.correct;
      ++out.correct;
    }
    ++out.confusion[t][p];
  }
  double sum = 0;
  for (auto& [id, c] : out.per_class) {
    c.accuracy = double(c.correct) / c.samples;
    sum += c.accuracy;
  }
  out.mean_class_accuracy = out.per_class.empty() ? 0 : sum / out.per_class.size();
  out.overall_accuracy = out.samples > 0 ? double(out.correct) / out.samples : 0;
  return out;
}

std::vector<BudgetPoint> RecallPrecisionVsBudget(const std::vector<TimedImage>& images,
                                                 const std::vector<double>& budgets_s) {
  int positives = 0;
  for (const TimedImage& im : images) positives += im.positives;
  std::vector<BudgetPoint> out;
  for (double b : budgets_s) {
    BudgetPoint p;
    p.budget_s = b;
    for (const TimedImage& im : images)
      for (const auto& [t, ok] : im.detections)
        if (t <= b) {
          ++p.detections;
          p.correct += ok;
        }
    p.recall = positives > 0 ? double(p.correct) / positives : 0;
    p.precision = p.detections > 0 ? double(p.correct) / p.detections : 0;
    out.push_back(p);
  }
  return out;
}

FrameGapHistogram FramesBetweenCorrect(const std::vector<bool>& f) {
  FrameGapHistogram out;
  int last = -1;
  long gap_sum = 0, gaps = 0;
  for (int i = 0; i < static_cast<int>(f.size()); ++i) {
    if (!f[i]) continue;
    ++out.correct_frames;
    if (last < 0) {
      out.leading = i;
    } else {
      const int g = i - last - 1;
      ++out.histogram[g];
      out.max_gap = std::max(out.max_gap, g);
      gap_sum += g;
      ++gaps;
    }
    last = i;
  }
  if (last < 0) out.leading = static_cast<int>(f.size());
  else out.trailing = static_cast<int>(f.size()) - 1 - last;
  out.mean_gap = gaps > 0 ? double(gap_sum) / gaps : 0;
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int BinIndex(const std::vector<double>& edges, double v) {
  for (std::size_t i = 0; i + 1 < edges.size(); ++i)
    if (edges[i] <= v && v < edges[i + 1]) return static_cast<int>(i);
  return -1;
}

}  // namespace testbed
