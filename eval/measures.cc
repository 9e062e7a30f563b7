#include "eval/measures.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "eval/pose_error.h"
#include "models/model_io.h"

namespace testbed {

// ------------------------------------------------------------------ pure functions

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

// -------------------------------------------------------------------- orchestration

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void Count(GroupRecall& g, bool correct) {
  ++g.gts;
  if (correct) ++g.correct;
  g.recall = double(g.correct) / g.gts;
}

std::string ValueText(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) {
    std::ostringstream os;
    os << v.get<double>();
    return os.str();
  }
  return v.dump();
}


nlohmann::json ReadStatsJson(const std::filesystem::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error(p.string() + ": cannot open for reading");
  try {
    nlohmann::json j;
    in >> j;
    return j;
  } catch (const std::exception& e) {
    throw std::runtime_error(p.string() + ": invalid JSON: " + e.what());
  }
}

// The knobs of one scene from its scene_stats.json (MeasureScores::per_knob).
void SceneKnobsFromStats(const nlohmann::json& j, std::map<std::string, nlohmann::json>* out) {
  if (!j.is_object()) return;
  for (const char* k : {"objects", "targets", "distractors"})
    if (j.contains(k) && j[k].is_number()) (*out)[k] = j[k];
  if (!j.contains("knobs") || !j["knobs"].is_object()) return;
  for (auto kv = j["knobs"].begin(); kv != j["knobs"].end(); ++kv) {
    const nlohmann::json& v = kv.value();
    if (v.is_number() || v.is_string() || v.is_boolean()) {
      (*out)[kv.key()] = v;
    } else if (v.is_array()) {
      bool numbers = !v.empty();
      double sum = 0;
      for (const nlohmann::json& e : v) {
        if (!e.is_number()) numbers = false;
        else sum += e.get<double>();
      }
      if (numbers) (*out)[kv.key() + "_mean"] = sum / v.size();
      else (*out)[kv.key() + "_count"] = static_cast<int>(v.size());
    }
  }
}

KnobBreakdown KnobFromObservations(const std::string& knob,
                                   const std::vector<std::pair<nlohmann::json, bool>>& obs,
                                   const MeasureOptions& opt) {
  KnobBreakdown kb;
  kb.knob = knob;
  bool numeric = !obs.empty();
  std::set<double> distinct;
  for (const auto& o : obs) {
    if (!o.first.is_number()) numeric = false;
    else distinct.insert(o.first.get<double>());
  }
  if (numeric && static_cast<int>(distinct.size()) > opt.knob_max_distinct && opt.knob_bins > 0) {
    const double lo = *distinct.begin(), hi = *distinct.rbegin();
    const int n = opt.knob_bins;
    const double w = (hi - lo) / n;
    auto label = [&](int b) {
      char buf[64];
      std::snprintf(buf, sizeof(buf), "%.3g-%.3g", lo + b * w, b + 1 == n ? hi : lo + (b + 1) * w);
      return std::string(buf);
    };
    for (const auto& o : obs) {
      const double v = o.first.get<double>();
      const int b = w > 0 ? std::min(n - 1, static_cast<int>((v - lo) / w)) : 0;
      Count(kb.by_value[label(b)], o.second);
    }
  } else {
    for (const auto& o : obs) Count(kb.by_value[ValueText(o.first)], o.second);
  }
  return kb;
}

}  // namespace

MeasureScores ComputeMeasures(const BopReader& reader, const std::string& split,
                              const std::vector<PoseEstimate>& estimates,
                              const std::vector<Detection2d>* boxes, const MeasureOptions& opt) {
  MeasureScores out;
  // Targets per (scene, im): obj -> inst_count.
  std::map<std::pair<int, int>, std::map<int, int>> targets;
  const bool have_targets_file = std::filesystem::exists(reader.Root() / opt.targets_file);
  if (have_targets_file) {
    for (const BopTarget& t : reader.Targets(opt.targets_file))
      if (t.inst_count > 0) targets[{t.scene_id, t.im_id}][t.obj_id] = t.inst_count;
  }
  // Knobs from scene_stats.json: per-scene files (what `testbed generate` writes) and the
  // legacy ROOT/scene_stats.json {"SCENE_ID": {"KNOB": value}}.
  std::map<int, std::map<std::string, nlohmann::json>> scene_knobs;
  const auto legacy_path = reader.Root() / "scene_stats.json";
  if (std::filesystem::exists(legacy_path)) {
    const nlohmann::json j = ReadStatsJson(legacy_path);
    if (j.is_object()) {
      for (auto it = j.begin(); it != j.end(); ++it) {
        int id = 0;
        try {
          id = std::stoi(it.key());
        } catch (const std::exception&) {
          throw std::runtime_error(legacy_path.string() + ": key '" + it.key() + "' is not a scene id");
        }
        if (it.value().is_object())
          for (auto kv = it.value().begin(); kv != it.value().end(); ++kv)
            scene_knobs[id][kv.key()] = kv.value();
      }
    }
  }
  std::map<std::string, std::vector<std::pair<nlohmann::json, bool>>> knob_obs;

  const std::map<int, ModelInfo> models_info = reader.ModelsInfo();
  std::map<int, ModelPoints> models;
  auto model_of = [&](int obj_id) -> const ModelPoints* {
    auto it = models.find(obj_id);
    if (it != models.end()) return &it->second;
    auto mi = models_info.find(obj_id);
    if (mi == models_info.end()) return nullptr;
    Mesh mesh = LoadMesh(reader.ModelPath(obj_id), 0.001);
    return &models.emplace(obj_id, ModelPoints::FromMesh(mesh, mi->second, obj_id)).first->second;
  };

  auto scene_loaded_mask = [&](const BopScene& sc, int im_id, int gt_id) -> cv::Mat {
    try {
      return reader.LoadMaskVisib(sc, im_id, gt_id) != 0;
    } catch (const std::exception&) {
      return cv::Mat();  // no mask: the GT cannot be segmented
    }
  };

  // Results grouped by image.
  std::map<std::pair<int, int>, std::vector<const PoseEstimate*>> ests_by_image;
  for (const PoseEstimate& e : estimates) ests_by_image[{e.scene_id, e.im_id}].push_back(&e);
  std::map<std::pair<int, int>, std::vector<const Detection2d*>> boxes_by_image;
  if (boxes)
    for (const Detection2d& d : *boxes) boxes_by_image[{d.scene_id, d.image_id}].push_back(&d);

  for (std::size_t i = 0; i + 1 < opt.visib_bin_edges.size(); ++i)
    out.per_visib_bin.push_back({opt.visib_bin_edges[i], opt.visib_bin_edges[i + 1], {}});
  for (std::size_t i = 0; i + 1 < opt.distance_bin_edges.size(); ++i)
    out.per_distance_bin.push_back({opt.distance_bin_edges[i], opt.distance_bin_edges[i + 1], {}});

  std::vector<std::pair<double, bool>> outcomes, box_outcomes;
  int tp = 0, fp = 0, recognised = 0, successes = 0, box_tp = 0, box_fp = 0;
  double guess_sum = 0;
  double guess_err_sum[4] = {0, 0, 0, 0};  // success e_t, e_a (deg); failure e_t, e_a
  std::vector<double> times;
  bool times_known = true;
  const double rec_rot = opt.recognition_rot_deg * M_PI / 180, suc_rot = opt.success_rot_deg * M_PI / 180;

  for (std::size_t i = 0; i + 1 < opt.clutter_bin_edges.size(); ++i)
    out.per_clutter_bin.push_back({opt.clutter_bin_edges[i], opt.clutter_bin_edges[i + 1], {}});
  bool any_clutter = false;
  bool any_segments = false;
  if (boxes)
    for (const Detection2d& d : *boxes) any_segments = any_segments || d.has_segmentation;
  SegmentationConfusion seg_total;
  std::vector<std::pair<int, int>> class_pairs;

  std::vector<TimedImage> timed_images;
  std::vector<double> timed_image_times;
  FrameGapHistogram gaps_total;
  bool any_video = false;
  double gap_sum = 0;
  int gap_count = 0;

  for (int scene_id : reader.Scenes(split)) {
    const BopScene scene = reader.LoadScene(split, scene_id);
    std::vector<bool> frame_correct;  // im_id order (scene.images is a sorted map)
    std::map<std::string, nlohmann::json> knobs_of_scene;
    if (auto it = scene_knobs.find(scene_id); it != scene_knobs.end()) knobs_of_scene = it->second;
    std::map<int, const nlohmann::json*> frame_stats;
    char scene_name[32];
    std::snprintf(scene_name, sizeof(scene_name), "%06d", scene_id);
    const auto stats_path = reader.Root() / split / scene_name / "scene_stats.json";
    nlohmann::json stats;
    if (std::filesystem::exists(stats_path)) {
      stats = ReadStatsJson(stats_path);
      SceneKnobsFromStats(stats, &knobs_of_scene);
      if (stats.contains("frames") && stats["frames"].is_array())
        for (const nlohmann::json& f : stats["frames"])
          if (f.is_object() && f.contains("im_id") && f["im_id"].is_number_integer())
            frame_stats[f["im_id"].get<int>()] = &f;
    }
    for (const auto& [im_id, img] : scene.images) {
      ++out.images;
      std::optional<double> clutter;
      std::map<std::string, nlohmann::json> knobs_of_image = knobs_of_scene;
      if (auto f = frame_stats.find(im_id); f != frame_stats.end()) {
        const nlohmann::json& fj = *f->second;
        if (fj.contains("clutter") && fj["clutter"].is_number()) clutter = fj["clutter"].get<double>();
        if (fj.contains("camera_elevation_deg") && fj["camera_elevation_deg"].is_number())
          knobs_of_image["camera_elevation_deg"] = fj["camera_elevation_deg"];
      }
      const std::pair<int, int> key{scene_id, im_id};
      // Targets of this image (computed when there is no targets file).
      std::map<int, int> inst;
      if (have_targets_file) {
        auto t = targets.find(key);
        if (t != targets.end()) inst = t->second;
      } else {
        for (const BopGt& g : img.gts)
          if (g.has_info && g.visib_fract >= opt.targets_visib_min) ++inst[g.obj_id];
      }
      // Valid GTs: the inst_count most visible of each target object.
      const int n_gt = static_cast<int>(img.gts.size());
      std::vector<bool> valid(n_gt, false);
      {
        std::vector<int> order(n_gt);
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
          return img.gts[a].visib_fract > img.gts[b].visib_fract;
        });
        std::map<int, int> used;
        for (int g : order) {
          auto it = inst.find(img.gts[g].obj_id);
          if (it != inst.end() && used[it->first] < it->second) {
            valid[g] = true;
            ++used[it->first];
          }
        }
      }
      int n_valid = 0;
      for (bool v : valid) n_valid += v;
      out.valid_gts += n_valid;

      const std::vector<const PoseEstimate*> no_ests;
      const auto eit = ests_by_image.find(key);
      const std::vector<const PoseEstimate*>& ests = eit == ests_by_image.end() ? no_ests : eit->second;
      out.estimates += static_cast<int>(ests.size());

      // Time of the image.
      std::optional<double> image_time;
      if (!opt.image_times.empty()) {
        auto t = opt.image_times.find(key);
        if (t != opt.image_times.end()) image_time = t->second;
        else times_known = false;
      } else if (!ests.empty()) {
        if (ests.front()->time_s < 0) times_known = false;
        else image_time = ests.front()->time_s;
      }
      if (image_time) times.push_back(*image_time);
      TimedImage timed;
      timed.positives = n_valid;

      // Pose matching per object: ADD(-S) < threshold x diameter; and 7.5 deg / 5 mm.
      std::vector<bool> gt_correct(n_gt, false), gt_recognised(n_gt, false);
      std::set<int> objs;
      for (const PoseEstimate* e : ests) objs.insert(e->obj_id);
      for (int obj : objs) {
        std::vector<const PoseEstimate*> oe;
        for (const PoseEstimate* e : ests)
          if (e->obj_id == obj) oe.push_back(e);
        std::vector<int> og;
        for (int g = 0; g < n_gt; ++g)
          if (img.gts[g].obj_id == obj) og.push_back(g);
        const ModelPoints* m = og.empty() ? nullptr : model_of(obj);
        std::vector<double> scores;
        std::vector<std::vector<double>> add(oe.size()), rec(oe.size());
        for (std::size_t i = 0; i < oe.size(); ++i) {
          scores.push_back(oe[i]->score);
          for (int g : og) {
            const Eigen::Isometry3d& gt = img.gts[g].cam_from_obj;
            double e_add = kInf;
            if (m) {
              const double d = (oe[i]->cam_from_obj.translation() - gt.translation()).norm();
              if (d < 2 * m->diameter) {
                e_add = m->symmetries.size() > 1 ? AddS(oe[i]->cam_from_obj, gt, *m)
                                                 : Add(oe[i]->cam_from_obj, gt, *m);
              }
              add[i].push_back(e_add / m->diameter);
              const RtError r = MinSymmetryRtError(oe[i]->cam_from_obj, gt, m->symmetries,
                                                   opt.recognition_trans_m, rec_rot);
              rec[i].push_back(std::max(r.rot_rad / rec_rot, r.trans_m / opt.recognition_trans_m));
            } else {
              add[i].push_back(kInf);
              rec[i].push_back(kInf);
            }
          }
        }
        const std::vector<int> match = GreedyMatch(scores, add, opt.add_threshold);
        for (std::size_t i = 0; i < oe.size(); ++i) {
          if (match[i] < 0) {
            ++fp;
            outcomes.push_back({oe[i]->score, false});
            timed.detections.push_back({image_time.value_or(0), false});
          } else if (valid[og[match[i]]]) {
            ++tp;
            gt_correct[og[match[i]]] = true;
            outcomes.push_back({oe[i]->score, true});
            timed.detections.push_back({image_time.value_or(0), true});
          }  // matched an ignored GT: not counted
        }
        const std::vector<int> rmatch = GreedyMatch(scores, rec, 1.0, /*inclusive=*/true);
        for (std::size_t i = 0; i < oe.size(); ++i)
          if (rmatch[i] >= 0 && valid[og[rmatch[i]]]) gt_recognised[og[rmatch[i]]] = true;
      }

      // An image without estimates has no time in the results (no row) and no detections
      // to time: it adds only its positives. Budgets come from the known times.
      if (image_time) timed_image_times.push_back(*image_time);
      timed_images.push_back(std::move(timed));
      bool frame_ok = false;
      for (int g = 0; g < n_gt; ++g) frame_ok = frame_ok || (valid[g] && gt_correct[g]);
      frame_correct.push_back(frame_ok);

      // Breakdowns over valid GTs.
      for (int g = 0; g < n_gt; ++g) {
        if (!valid[g]) continue;
        const BopGt& gt = img.gts[g];
        if (gt_recognised[g]) ++recognised;
        Count(out.per_object[gt.obj_id], gt_correct[g]);
        const int vb = BinIndex(opt.visib_bin_edges, gt.visib_fract);
        if (vb >= 0) Count(out.per_visib_bin[vb].recall, gt_correct[g]);
        const int db = BinIndex(opt.distance_bin_edges, gt.cam_from_obj.translation().norm());
        if (db >= 0) Count(out.per_distance_bin[db].recall, gt_correct[g]);
        if (clutter) {
          any_clutter = true;
          const int cb = BinIndex(opt.clutter_bin_edges, *clutter);
          if (cb >= 0) {
            Count(out.per_clutter_bin[cb].recall, gt_correct[g]);
            ++out.clutter_gts;
          }
        }
        for (const auto& [k, v] : knobs_of_image) knob_obs[k].push_back({v, gt_correct[g]});
      }

      // One guess per image (paper 003).
      {
        const PoseEstimate* guess = nullptr;
        for (const PoseEstimate* e : ests)
          if (!guess || e->score > guess->score) guess = e;
        bool present = false, success = false;
        double best_cost = kInf, best_success_cost = kInf;
        RtError best{}, best_success{};
        if (guess) {
          const ModelPoints* m = nullptr;
          for (int g = 0; g < n_gt; ++g) {
            if (!valid[g] || img.gts[g].obj_id != guess->obj_id) continue;
            present = true;
            if (!m) m = model_of(guess->obj_id);
            const std::vector<Eigen::Isometry3d> none;
            const RtError r = MinSymmetryRtError(guess->cam_from_obj, img.gts[g].cam_from_obj,
                                                 m ? m->symmetries : none, opt.success_trans_m,
                                                 M_PI / 9);
            const double c = r.trans_m * r.trans_m / (opt.success_trans_m * opt.success_trans_m) +
                             r.rot_rad * r.rot_rad / (M_PI / 9 * M_PI / 9);
            if (c < best_cost) {
              best_cost = c;
              best = r;
            }
            if (r.trans_m <= opt.success_trans_m && r.rot_rad <= suc_rot) {
              success = true;
              if (c < best_success_cost) {
                best_success_cost = c;
                best_success = r;
              }
            }
          }
        }
        successes += success;
        guess_sum += GuessScore(n_valid > 0, guess != nullptr, present, best.trans_m, best.rot_rad,
                                opt.success_trans_m, M_PI / 9);
        // Guess statistics: exactly one class per image.
        GuessStats& gs = out.guess_stats;
        ++gs.images;
        if (!guess) {
          ++gs.no_guess;
          if (n_valid > 0) ++gs.no_guess_with_objects;
        } else {
          ++gs.guesses_by_object[guess->obj_id];
          if (success) {
            ++gs.successes;
            guess_err_sum[0] += best_success.trans_m;
            guess_err_sum[1] += best_success.rot_rad * 180 / M_PI;
          } else if (present) {
            ++gs.failures;
            guess_err_sum[2] += best.trans_m;
            guess_err_sum[3] += best.rot_rad * 180 / M_PI;
          } else if (std::any_of(img.gts.begin(), img.gts.end(),
                                 [&](const BopGt& g) { return g.obj_id == guess->obj_id; })) {
            ++gs.ignored_only;
          } else {
            ++gs.confusions;
            ++gs.confusions_by_object[guess->obj_id];
          }
        }
      }

      // 2D boxes (PASCAL overlap).
      if (boxes) {
        const std::vector<const Detection2d*> none;
        const auto bit = boxes_by_image.find(key);
        const std::vector<const Detection2d*>& bs = bit == boxes_by_image.end() ? none : bit->second;
        std::vector<double> scores;
        std::vector<std::vector<double>> err(bs.size());
        for (std::size_t i = 0; i < bs.size(); ++i) {
          scores.push_back(bs[i]->score);
          for (int g = 0; g < n_gt; ++g) {
            const auto ext = BopBoxExtent(img.gts[g].bbox_visib);
            err[i].push_back(ext && img.gts[g].obj_id == bs[i]->category_id
                                 ? 1.0 - BoxIoU(bs[i]->bbox, *ext)
                                 : kInf);
          }
        }
        const std::vector<int> match = GreedyMatch(scores, err, 1.0 - opt.iou_threshold, true);
        for (std::size_t i = 0; i < bs.size(); ++i) {
          if (match[i] < 0) {
            ++box_fp;
            box_outcomes.push_back({bs[i]->score, false});
          } else if (valid[match[i]]) {
            ++box_tp;
            box_outcomes.push_back({bs[i]->score, true});
          }
        }
        // Segments (masks of the 2D detections) vs GT visible masks (paper 004).
        if (any_segments) {
          std::vector<const Detection2d*> segs;
          for (const Detection2d* d : bs)
            if (d->has_segmentation) segs.push_back(d);
          std::vector<cv::Mat> seg_masks;
          for (const Detection2d* d : segs) seg_masks.push_back(DecodeRle(d->segmentation) != 0);
          std::vector<std::vector<double>> cost(n_gt);
          for (int g = 0; g < n_gt; ++g) {
            if (segs.empty()) break;
            const cv::Mat gm = scene_loaded_mask(scene, im_id, img.gts[g].gt_id);
            for (const cv::Mat& sm : seg_masks) {
              double iou = 0;
              if (!gm.empty() && gm.size() == sm.size()) {
                const int inter = cv::countNonZero(gm & sm), uni = cv::countNonZero(gm | sm);
                iou = uni > 0 ? double(inter) / uni : 0;
              }
              cost[g].push_back(1.0 - iou);
            }
          }
          std::vector<int> g2s;
          ConfusionFromCosts(cost, static_cast<int>(segs.size()), 1.0 - opt.segment_min_iou + 1e-12, &g2s);
          std::vector<bool> seg_used(segs.size(), false);
          for (int g = 0; g < n_gt; ++g) {
            if (g2s[g] >= 0) seg_used[g2s[g]] = true;
            if (!valid[g]) continue;
            if (g2s[g] >= 0) {
              ++seg_total.tp;
              class_pairs.push_back({img.gts[g].obj_id, segs[g2s[g]]->category_id});
            } else {
              ++seg_total.fn;
            }
          }
          for (bool u : seg_used) seg_total.fp += !u;
        }
      }
    }
    if (frame_correct.size() >= 2) {
      any_video = true;
      const FrameGapHistogram h = FramesBetweenCorrect(frame_correct);
      for (const auto& [gap, n] : h.histogram) {
        gaps_total.histogram[gap] += n;
        gap_sum += double(gap) * n;
        gap_count += n;
      }
      gaps_total.correct_frames += h.correct_frames;
      gaps_total.leading += h.leading;
      gaps_total.trailing += h.trailing;
      gaps_total.max_gap = std::max(gaps_total.max_gap, h.max_gap);
    }
  }

  if (times_known && !timed_image_times.empty()) {
    std::vector<double> sorted = timed_image_times;
    std::sort(sorted.begin(), sorted.end());
    std::vector<double> budgets;
    for (int k = 1; k <= 20; ++k) {
      const std::size_t idx = std::min(sorted.size() - 1, (sorted.size() * k + 19) / 20 - 1);
      if (budgets.empty() || sorted[idx] > budgets.back()) budgets.push_back(sorted[idx]);
    }
    out.recall_vs_budget = RecallPrecisionVsBudget(timed_images, budgets);
  }
  if (any_video) {
    gaps_total.mean_gap = gap_count > 0 ? gap_sum / gap_count : 0;
    out.frame_gaps = gaps_total;
  }

  out.recall = out.valid_gts > 0 ? double(tp) / out.valid_gts : 0;
  out.precision = tp + fp > 0 ? double(tp) / (tp + fp) : 0;
  out.pr_curve = PrecisionRecallCurve(outcomes, out.valid_gts);
  out.auc = AreaUnderPr(out.pr_curve);
  out.recognition_rate = out.valid_gts > 0 ? double(recognised) / out.valid_gts : 0;
  out.success_rate = out.images > 0 ? double(successes) / out.images : 0;
  out.guess_score = out.images > 0 ? guess_sum / out.images : 0;
  {
    GuessStats& gs = out.guess_stats;
    if (gs.successes > 0) {
      gs.success_mean_trans_m = guess_err_sum[0] / gs.successes;
      gs.success_mean_rot_deg = guess_err_sum[1] / gs.successes;
    }
    if (gs.failures > 0) {
      gs.failure_mean_trans_m = guess_err_sum[2] / gs.failures;
      gs.failure_mean_rot_deg = guess_err_sum[3] / gs.failures;
    }
  }
  if (boxes) {
    out.detection_rate = out.valid_gts > 0 ? double(box_tp) / out.valid_gts : 0;
    out.fppi = out.images > 0 ? double(box_fp) / out.images : 0;
    std::stable_sort(box_outcomes.begin(), box_outcomes.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    int ctp = 0, cfp = 0;
    for (const auto& [score, ok] : box_outcomes) {
      (ok ? ctp : cfp) += 1;
      out.fppi_curve.push_back({score, out.images > 0 ? double(cfp) / out.images : 0,
                                out.valid_gts > 0 ? double(ctp) / out.valid_gts : 0});
    }
  }
  if (times_known && !times.empty()) out.time_per_image_s = Median(times);
  if (!any_clutter) out.per_clutter_bin.clear();
  if (any_segments) {
    out.segmentation = seg_total;
    out.classification = ClassificationAccuracy(class_pairs);
  }
  for (const auto& [k, obs] : knob_obs) out.per_knob.push_back(KnobFromObservations(k, obs, opt));
  return out;
}

namespace {

nlohmann::json GroupJson(const GroupRecall& g) {
  return {{"gts", g.gts}, {"correct", g.correct}, {"recall", g.recall}};
}

nlohmann::json ArJson(const RecallSummary& r, bool has_vsd) {
  nlohmann::json j = {{"targets", r.targets},
                      {"bop19_average_recall", r.ar},
                      {"bop19_average_recall_mssd", r.ar_mssd},
                      {"bop19_average_recall_mspd", r.ar_mspd}};
  if (has_vsd) j["bop19_average_recall_vsd"] = r.ar_vsd;
  return j;
}

}  // namespace

std::string FormatScoresJson(const Bop19Scores& bop, const MeasureScores& m) {
  nlohmann::json j;
  j["bop19_average_recall"] = bop.bop19_average_recall;
  if (bop.has_vsd) j["bop19_average_recall_vsd"] = bop.bop19_average_recall_vsd;
  j["bop19_average_recall_mssd"] = bop.bop19_average_recall_mssd;
  j["bop19_average_recall_mspd"] = bop.bop19_average_recall_mspd;
  if (bop.average_time_per_image_s >= 0)
    j["bop19_average_time_per_image"] = bop.average_time_per_image_s;
  j["recall"] = m.recall;
  j["precision"] = m.precision;
  j["auc"] = m.auc;
  j["recognition_rate"] = m.recognition_rate;
  j["success_rate"] = m.success_rate;
  j["guess_score"] = m.guess_score;
  if (m.detection_rate) j["detection_rate"] = *m.detection_rate;
  if (m.fppi) j["fppi"] = *m.fppi;
  if (m.time_per_image_s) j["time_per_image_s"] = *m.time_per_image_s;
  if (m.segmentation) {
    j["segmentation_accuracy"] = m.segmentation->Accuracy();
    j["segmentation"] = {{"tp", m.segmentation->tp}, {"fn", m.segmentation->fn}, {"fp", m.segmentation->fp}};
  }
  if (m.classification) {
    const ClassificationScores& c = *m.classification;
    j["classification_accuracy"] = c.mean_class_accuracy;
    nlohmann::json pc = nlohmann::json::object(), cm = nlohmann::json::object();
    for (const auto& [id, k] : c.per_class)
      pc[std::to_string(id)] = {{"samples", k.samples}, {"correct", k.correct}, {"accuracy", k.accuracy}};
    for (const auto& [t, row] : c.confusion)
      for (const auto& [p, n] : row) cm[std::to_string(t)][std::to_string(p)] = n;
    j["classification"] = {{"overall_accuracy", c.overall_accuracy}, {"samples", c.samples},
                           {"per_class", pc}, {"confusion", cm}};
  }
  if (!m.recall_vs_budget.empty()) {
    nlohmann::json curve = nlohmann::json::array();
    for (const BudgetPoint& b : m.recall_vs_budget)
      curve.push_back({{"budget_s", b.budget_s}, {"detections", b.detections}, {"correct", b.correct},
                       {"recall", b.recall}, {"precision", b.precision}});
    j["recall_vs_time_budget"] = curve;
  }
  if (m.frame_gaps) {
    const FrameGapHistogram& g = *m.frame_gaps;
    nlohmann::json hist = nlohmann::json::object();
    for (const auto& [gap, n] : g.histogram) hist[std::to_string(gap)] = n;
    j["frames_between_detections"] = {{"histogram", hist}, {"correct_frames", g.correct_frames},
                                      {"leading", g.leading}, {"trailing", g.trailing},
                                      {"max_gap", g.max_gap}, {"mean_gap", g.mean_gap}};
  }
  {
    const GuessStats& g = m.guess_stats;
    nlohmann::json gj = {{"images", g.images},
                         {"no_guess", g.no_guess},
                         {"no_guess_with_objects", g.no_guess_with_objects},
                         {"successes", g.successes},
                         {"failures", g.failures},
                         {"ignored_only", g.ignored_only},
                         {"confusions", g.confusions}};
    if (g.success_mean_trans_m) gj["success_mean_trans_error_m"] = *g.success_mean_trans_m;
    if (g.success_mean_rot_deg) gj["success_mean_rot_error_deg"] = *g.success_mean_rot_deg;
    if (g.failure_mean_trans_m) gj["failure_mean_trans_error_m"] = *g.failure_mean_trans_m;
    if (g.failure_mean_rot_deg) gj["failure_mean_rot_error_deg"] = *g.failure_mean_rot_deg;
    nlohmann::json by = nlohmann::json::object(), conf = nlohmann::json::object();
    for (const auto& [id, n] : g.guesses_by_object) by[std::to_string(id)] = n;
    for (const auto& [id, n] : g.confusions_by_object) conf[std::to_string(id)] = n;
    gj["guesses_by_object"] = by;
    gj["confusions_by_object"] = conf;
    j["guess_stats"] = gj;
  }
  j["images"] = m.images;
  j["counts"] = {{"valid_gts", m.valid_gts},
                 {"estimates", m.estimates},
                 {"bop19_images_with_targets", bop.images},
                 {"bop19_targets", bop.targets},
                 {"bop19_estimates_used", bop.estimates_used}};
  j["definitions"] = {
      {"recall", "valid GTs with ADD(-S) < 0.1 diameter (greedy by score) / valid GTs"},
      {"precision", "correct estimates / (correct + unmatched)"},
      {"auc", "all-point interpolated area under the pose precision-recall curve"},
      {"recognition_rate", "valid GTs matched within 7.5 deg and 5 mm / valid GTs"},
      {"success_rate", "images whose top guess is within 3 cm and 20 deg of a valid GT / images"},
      {"guess_score", "mean per-image u of paper 003 (t_max 3 cm, a_max pi/9)"},
      {"guess_stats", "paper 003's top guess per image, one class each: no_guess, successes (as success_rate), failures (object has a valid GT, none within bounds), ignored_only (its GTs all below the visibility minimum), confusions (object has no GT in the image); mean e_t (m) and e_a (deg) of successes and of failures (best instance and symmetry); per guessed obj_id guesses and confusions"},
      {"detection_rate", "valid GTs with a 2D box of IoU >= 0.5 vs bbox_visib / valid GTs"},
      {"fppi", "2D boxes matching no GT / images"},
      {"time_per_image_s", "median seconds per image"},
      {"recall_vs_time_budget", "recall / precision counting only images finished within each budget (budgets: image-time quantiles k/20)"},
      {"frames_between_detections", "over each scene's images in im_id order: histogram of runs of frames without a recalled valid GT between frames with one"},
      {"segmentation_accuracy", "TP / (TP + FN + FP): 2D detection masks vs GT mask_visib, IoU >= 0.5 (only with masks)"},
      {"classification_accuracy", "mean over GT classes of correct labels among segmented valid GTs (only with masks)"}};
  nlohmann::json by_obj = nlohmann::json::object();
  for (const auto& [id, g] : m.per_object) by_obj[std::to_string(id)] = GroupJson(g);
  for (const auto& [id, r] : bop.per_object) {
    if (r.targets == 0) continue;
    nlohmann::json& o = by_obj[std::to_string(id)];
    const nlohmann::json ar = ArJson(r, bop.has_vsd);
    for (auto& kv : ar.items()) o[kv.key()] = kv.value();
  }
  auto label = [](double a, double b, const char* unit) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.2f-%.2f%s", a, b, unit);
    return std::string(buf);
  };
  nlohmann::json vis = nlohmann::json::object();
  for (std::size_t i = 0; i < m.per_visib_bin.size(); ++i) {
    const BinRecall& b = m.per_visib_bin[i];
    nlohmann::json o = GroupJson(b.recall);
    o["min"] = b.min;
    o["max"] = std::min(b.max, 1.0);
    if (i < bop.per_visib_bin.size()) {
      const nlohmann::json ar = ArJson(bop.per_visib_bin[i].recall, bop.has_vsd);
      for (auto& kv : ar.items()) o[kv.key()] = kv.value();
    }
    if (b.recall.gts > 0 || (i < bop.per_visib_bin.size() && bop.per_visib_bin[i].recall.targets > 0))
      vis[label(b.min, std::min(b.max, 1.0), "")] = o;
  }
  nlohmann::json dist = nlohmann::json::object();
  for (const BinRecall& b : m.per_distance_bin) {
    if (b.recall.gts == 0) continue;
    nlohmann::json o = GroupJson(b.recall);
    o["min"] = b.min;
    o["max"] = b.max;
    char open_end[32];
    std::snprintf(open_end, sizeof(open_end), "%.2f+ m", b.min);
    dist[b.max > 1e8 ? std::string(open_end) : label(b.min, b.max, " m")] = o;
  }
  j["breakdowns"] = {{"object", by_obj}, {"visibility", vis}, {"distance", dist}};
  if (!m.per_clutter_bin.empty()) {
    nlohmann::json cl = nlohmann::json::object();
    for (const BinRecall& b : m.per_clutter_bin) {
      if (b.recall.gts == 0) continue;
      nlohmann::json o = GroupJson(b.recall);
      o["min"] = b.min;
      char buf[48];
      if (b.max > 1e8) {
        std::snprintf(buf, sizeof(buf), ">%.0f %%", b.min * 100);
      } else {
        o["max"] = b.max;
        std::snprintf(buf, sizeof(buf), "%.0f-%.0f %%", b.min * 100, b.max * 100);
      }
      cl[buf] = o;
    }
    j["breakdowns"]["clutter"] = cl;
  }
  // Curves, thinned to at most 200 points (the last point always kept).
  auto thin = [](std::size_t n, std::size_t i) {
    return n <= 200 || i + 1 == n || i % ((n + 199) / 200) == 0;
  };
  nlohmann::json pr = nlohmann::json::array();
  for (std::size_t i = 0; i < m.pr_curve.size(); ++i)
    if (thin(m.pr_curve.size(), i))
      pr.push_back({{"recall", m.pr_curve[i].recall}, {"precision", m.pr_curve[i].precision},
                    {"score", m.pr_curve[i].score}});
  j["pr_curve"] = pr;
  if (m.detection_rate) {
    nlohmann::json fc = nlohmann::json::array();
    for (std::size_t i = 0; i < m.fppi_curve.size(); ++i)
      if (thin(m.fppi_curve.size(), i))
        fc.push_back({{"fppi", m.fppi_curve[i].fppi}, {"detection_rate", m.fppi_curve[i].detection_rate},
                      {"score", m.fppi_curve[i].score}});
    j["fppi_curve"] = fc;
  }
  if (!m.per_knob.empty()) {
    nlohmann::json k = nlohmann::json::object();
    for (const KnobBreakdown& kb : m.per_knob) {
      nlohmann::json v = nlohmann::json::object();
      for (const auto& [val, g] : kb.by_value) v[val] = GroupJson(g);
      k[kb.knob] = v;
    }
    j["breakdowns"]["knobs"] = k;
  }
  return j.dump(2);
}

std::vector<std::string> RegressionsAgainstBaseline(const std::string& scores_json,
                                                    const std::string& baseline_json, double tol,
                                                    const std::string& baseline_name) {
  auto parse = [](const std::string& t, const std::string& name) {
    try {
      nlohmann::json j = nlohmann::json::parse(t);
      if (!j.is_object()) throw std::invalid_argument(name + ": expected a JSON object");
      return j;
    } catch (const nlohmann::json::parse_error& e) {
      throw std::invalid_argument(name + ": invalid JSON: " + e.what());
    }
  };
  const nlohmann::json s = parse(scores_json, "scores");
  const nlohmann::json b = parse(baseline_json, baseline_name);
  static const std::set<std::string> kHigher = {
      "recall", "precision", "auc", "detection_rate", "recognition_rate", "success_rate",
      "guess_score", "segmentation_accuracy", "classification_accuracy"};
  std::vector<std::string> out;
  char buf[256];
  for (auto it = b.begin(); it != b.end(); ++it) {
    const std::string& k = it.key();
    if (!it.value().is_number() || !s.contains(k) || !s.at(k).is_number()) continue;
    const double bv = it.value().get<double>(), sv = s.at(k).get<double>();
    const bool higher = kHigher.count(k) ||
                        (k.rfind("bop19_average_recall", 0) == 0);
    if (higher && sv < bv - tol) {
      std::snprintf(buf, sizeof(buf), "%s %.4f < baseline %.4f - %.4f", k.c_str(), sv, bv, tol);
      out.push_back(buf);
    } else if (k == "fppi" && sv > bv + tol) {
      std::snprintf(buf, sizeof(buf), "%s %.4f > baseline %.4f + %.4f", k.c_str(), sv, bv, tol);
      out.push_back(buf);
    }
  }
  return out;
}

}  // namespace testbed
