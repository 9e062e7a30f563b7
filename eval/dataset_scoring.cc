#include "eval/dataset_scoring.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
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

// ---------------------------------------------------------------- inputs of a split

using ImageKey = std::pair<int, int>;  // (scene_id, im_id)
using Knobs = std::map<std::string, nlohmann::json>;

// Targets per (scene, im): obj -> inst_count, from the targets file.
std::map<ImageKey, std::map<int, int>> ReadTargets(const BopReader& reader, const std::string& file) {
  std::map<ImageKey, std::map<int, int>> targets;
  for (const BopTarget& t : reader.Targets(file))
    if (t.inst_count > 0) targets[{t.scene_id, t.im_id}][t.obj_id] = t.inst_count;
  return targets;
}

// The legacy ROOT/scene_stats.json {"SCENE_ID": {"KNOB": value}}; empty without it.
std::map<int, Knobs> ReadLegacySceneKnobs(const BopReader& reader) {
  std::map<int, Knobs> scene_knobs;
  const auto legacy_path = reader.Root() / "scene_stats.json";
  if (!std::filesystem::exists(legacy_path)) return scene_knobs;
  const nlohmann::json j = ReadStatsJson(legacy_path);
  if (!j.is_object()) return scene_knobs;
  for (auto it = j.begin(); it != j.end(); ++it) {
    int id = 0;
    try {
      id = std::stoi(it.key());
    } catch (const std::exception&) {
      throw std::runtime_error(legacy_path.string() + ": key '" + it.key() + "' is not a scene id");
    }
    if (it.value().is_object())
      for (auto kv = it.value().begin(); kv != it.value().end(); ++kv) scene_knobs[id][kv.key()] = kv.value();
  }
  return scene_knobs;
}

// Model points loaded on first use (a model no estimate needs is never read).
class ModelCache {
 public:
  explicit ModelCache(const BopReader& reader) : reader_(reader), info_(reader.ModelsInfo()) {}
  const ModelPoints* Get(int obj_id) {
    auto it = models_.find(obj_id);
    if (it != models_.end()) return &it->second;
    auto mi = info_.find(obj_id);
    if (mi == info_.end()) return nullptr;
    Mesh mesh = LoadMesh(reader_.ModelPath(obj_id), 0.001);
    return &models_.emplace(obj_id, ModelPoints::FromMesh(mesh, mi->second, obj_id)).first->second;
  }

 private:
  const BopReader& reader_;
  const std::map<int, ModelInfo> info_;
  std::map<int, ModelPoints> models_;
};

template <typename T>
const std::vector<const T*>& Lookup(const std::map<ImageKey, std::vector<const T*>>& by_image, const ImageKey& key) {
  static const std::vector<const T*> kNone;
  const auto it = by_image.find(key);
  return it == by_image.end() ? kNone : it->second;
}

std::vector<BinRecall> EmptyBins(const std::vector<double>& edges) {
  std::vector<BinRecall> bins;
  for (std::size_t i = 0; i + 1 < edges.size(); ++i) bins.push_back({edges[i], edges[i + 1], {}});
  return bins;
}

// What a scene's SPLIT/{scene:06d}/scene_stats.json adds: its knobs and per-image frames.
struct SceneStats {
  nlohmann::json json;
  Knobs knobs;
  std::map<int, const nlohmann::json*> frames;  // by im_id, into json
};

void ReadSceneStats(const BopReader& reader, const std::string& split, int scene_id, SceneStats* st) {
  char scene_name[32];
  std::snprintf(scene_name, sizeof(scene_name), "%06d", scene_id);
  const auto stats_path = reader.Root() / split / scene_name / "scene_stats.json";
  if (!std::filesystem::exists(stats_path)) return;
  st->json = ReadStatsJson(stats_path);
  SceneKnobsFromStats(st->json, &st->knobs);
  const nlohmann::json& stats = st->json;
  if (stats.contains("frames") && stats["frames"].is_array())
    for (const nlohmann::json& f : stats["frames"])
      if (f.is_object() && f.contains("im_id") && f["im_id"].is_number_integer())
        st->frames[f["im_id"].get<int>()] = &f;
}

// ------------------------------------------------------------------- one image

// Running totals over the images of the split.
struct Totals {
  std::vector<std::pair<double, bool>> outcomes, box_outcomes;
  int tp = 0, fp = 0, recognised = 0, successes = 0, box_tp = 0, box_fp = 0;
  int within_1cm_10deg = 0;  // paper 000
  double guess_sum = 0;
  double guess_err_sum[4] = {0, 0, 0, 0};  // success e_t, e_a (deg); failure e_t, e_a
  std::vector<double> times;
  bool times_known = true;
  bool any_clutter = false;
  SegmentationConfusion seg_total;
  std::vector<std::pair<int, int>> class_pairs;
  std::vector<TimedImage> timed_images;
  std::vector<double> timed_image_times;
  FrameGapHistogram gaps_total;
  bool any_video = false;
  double gap_sum = 0;
  int gap_count = 0;
  std::map<std::string, std::vector<std::pair<nlohmann::json, bool>>> knob_obs;
  PlaceTotals places;  // paper 001
  std::map<std::string, std::vector<std::pair<nlohmann::json, bool>>> place_knob_matched, place_knob_localised;
};

// One image of the split with what is known about it.
struct ImageInput {
  const BopScene* scene = nullptr;
  int im_id = 0;
  const BopImage* img = nullptr;
  std::vector<bool> valid;
  int n_valid = 0;
  const std::vector<const PoseEstimate*>* ests = nullptr;
  std::optional<double> time_s;
  std::optional<double> clutter;
  Knobs knobs;
};

// The image's time: options.image_times, else the results' time column.
std::optional<double> ImageTime(const MeasureOptions& opt, const ImageKey& key,
                                const std::vector<const PoseEstimate*>& ests, bool* times_known) {
  if (!opt.image_times.empty()) {
    auto t = opt.image_times.find(key);
    if (t != opt.image_times.end()) return t->second;
    *times_known = false;
  } else if (!ests.empty()) {
    if (ests.front()->time_s < 0) *times_known = false;
    else return ests.front()->time_s;
  }
  return std::nullopt;
}

// Pose matching per object: ADD(-S) < threshold x diameter (greedy, counted into the PR
// outcomes); and 7.5 deg / 5 mm (recognition). Sets per GT correct / recognised.
void MatchPoses(const ImageInput& in, const MeasureOptions& opt, ModelCache& models, Totals* t,
                TimedImage* timed, std::vector<bool>* gt_correct, std::vector<bool>* gt_recognised,
                std::vector<bool>* gt_1cm) {
  const BopImage& img = *in.img;
  const int n_gt = static_cast<int>(img.gts.size());
  const double rec_rot = opt.recognition_rot_deg * M_PI / 180;
  std::set<int> objs;
  for (const PoseEstimate* e : *in.ests) objs.insert(e->obj_id);
  for (int obj : objs) {
    std::vector<const PoseEstimate*> oe;
    for (const PoseEstimate* e : *in.ests)
      if (e->obj_id == obj) oe.push_back(e);
    std::vector<int> og;
    for (int g = 0; g < n_gt; ++g)
      if (img.gts[g].obj_id == obj) og.push_back(g);
    const ModelPoints* m = og.empty() ? nullptr : models.Get(obj);
    std::vector<double> scores;
    std::vector<std::vector<double>> add(oe.size()), rec(oe.size()), cm1(oe.size());
    const double cm1_rot = opt.pose_1cm_rot_deg * M_PI / 180;
    for (std::size_t i = 0; i < oe.size(); ++i) {
      scores.push_back(oe[i]->score);
      for (int g : og) {
        const Eigen::Isometry3d& gt = img.gts[g].cam_from_obj;
        if (!m) {
          add[i].push_back(kInf);
          rec[i].push_back(kInf);
          cm1[i].push_back(kInf);
          continue;
        }
        double e_add = kInf;
        const double d = (oe[i]->cam_from_obj.translation() - gt.translation()).norm();
        if (d < 2 * m->diameter)
          e_add = m->symmetries.size() > 1 ? AddS(oe[i]->cam_from_obj, gt, *m) : Add(oe[i]->cam_from_obj, gt, *m);
        add[i].push_back(e_add / m->diameter);
        const RtError r = MinSymmetryRtError(oe[i]->cam_from_obj, gt, m->symmetries, opt.recognition_trans_m, rec_rot);
        rec[i].push_back(std::max(r.rot_rad / rec_rot, r.trans_m / opt.recognition_trans_m));
        const RtError r1 = MinSymmetryRtError(oe[i]->cam_from_obj, gt, m->symmetries, opt.pose_1cm_trans_m, cm1_rot);
        cm1[i].push_back(std::max(r1.rot_rad / cm1_rot, r1.trans_m / opt.pose_1cm_trans_m));
      }
    }
    const std::vector<int> match = GreedyMatch(scores, add, opt.add_threshold);
    for (std::size_t i = 0; i < oe.size(); ++i) {
      if (match[i] < 0) {
        ++t->fp;
        t->outcomes.push_back({oe[i]->score, false});
        timed->detections.push_back({in.time_s.value_or(0), false});
      } else if (in.valid[og[match[i]]]) {
        ++t->tp;
        (*gt_correct)[og[match[i]]] = true;
        t->outcomes.push_back({oe[i]->score, true});
        timed->detections.push_back({in.time_s.value_or(0), true});
      }  // matched an ignored GT: not counted
    }
    const std::vector<int> rmatch = GreedyMatch(scores, rec, 1.0, /*inclusive=*/true);
    for (std::size_t i = 0; i < oe.size(); ++i)
      if (rmatch[i] >= 0 && in.valid[og[rmatch[i]]]) (*gt_recognised)[og[rmatch[i]]] = true;
    const std::vector<int> cmatch = GreedyMatch(scores, cm1, 1.0, /*inclusive=*/true);
    for (std::size_t i = 0; i < oe.size(); ++i)
      if (cmatch[i] >= 0 && in.valid[og[cmatch[i]]]) (*gt_1cm)[og[cmatch[i]]] = true;
  }
}

// Breakdowns over the valid GTs of one image.
void CountBreakdowns(const ImageInput& in, const MeasureOptions& opt, const std::vector<bool>& gt_correct,
                     const std::vector<bool>& gt_recognised, MeasureScores* out, Totals* t) {
  for (std::size_t g = 0; g < in.img->gts.size(); ++g) {
    if (!in.valid[g]) continue;
    const BopGt& gt = in.img->gts[g];
    if (gt_recognised[g]) ++t->recognised;
    Count(out->per_object[gt.obj_id], gt_correct[g]);
    const int vb = BinIndex(opt.visib_bin_edges, gt.visib_fract);
    if (vb >= 0) Count(out->per_visib_bin[vb].recall, gt_correct[g]);
    const int db = BinIndex(opt.distance_bin_edges, gt.cam_from_obj.translation().norm());
    if (db >= 0) Count(out->per_distance_bin[db].recall, gt_correct[g]);
    if (in.clutter) {
      t->any_clutter = true;
      const int cb = BinIndex(opt.clutter_bin_edges, *in.clutter);
      if (cb >= 0) {
        Count(out->per_clutter_bin[cb].recall, gt_correct[g]);
        ++out->clutter_gts;
      }
    }
    for (const auto& [k, v] : in.knobs) t->knob_obs[k].push_back({v, gt_correct[g]});
  }
}

// The errors of one guess to the valid GTs of its object (paper 003).
struct GuessMatch {
  bool present = false, success = false;
  RtError best{}, best_success{};
};

GuessMatch MatchGuess(const ImageInput& in, const PoseEstimate& guess, const MeasureOptions& opt,
                      ModelCache& models) {
  GuessMatch gm;
  const double suc_rot = opt.success_rot_deg * M_PI / 180;
  double best_cost = kInf, best_success_cost = kInf;
  const ModelPoints* m = nullptr;
  const std::vector<BopGt>& gts = in.img->gts;
  for (std::size_t g = 0; g < gts.size(); ++g) {
    if (!in.valid[g] || gts[g].obj_id != guess.obj_id) continue;
    gm.present = true;
    if (!m) m = models.Get(guess.obj_id);
    const std::vector<Eigen::Isometry3d> none;
    const RtError r = MinSymmetryRtError(guess.cam_from_obj, gts[g].cam_from_obj, m ? m->symmetries : none,
                                         opt.success_trans_m, M_PI / 9);
    const double c = r.trans_m * r.trans_m / (opt.success_trans_m * opt.success_trans_m) +
                     r.rot_rad * r.rot_rad / (M_PI / 9 * M_PI / 9);
    if (c < best_cost) {
      best_cost = c;
      gm.best = r;
    }
    if (r.trans_m <= opt.success_trans_m && r.rot_rad <= suc_rot) {
      gm.success = true;
      if (c < best_success_cost) {
        best_success_cost = c;
        gm.best_success = r;
      }
    }
  }
  return gm;
}

// One guess per image (paper 003): success rate, guess score and the guess statistics.
void ScoreGuess(const ImageInput& in, const MeasureOptions& opt, ModelCache& models, GuessStats* gs, Totals* t) {
  const PoseEstimate* guess = nullptr;
  for (const PoseEstimate* e : *in.ests)
    if (!guess || e->score > guess->score) guess = e;
  const GuessMatch gm = guess ? MatchGuess(in, *guess, opt, models) : GuessMatch{};
  t->successes += gm.success;
  t->guess_sum += GuessScore(in.n_valid > 0, guess != nullptr, gm.present, gm.best.trans_m, gm.best.rot_rad,
                             opt.success_trans_m, M_PI / 9);
  // Guess statistics: exactly one class per image.
  ++gs->images;
  if (!guess) {
    ++gs->no_guess;
    if (in.n_valid > 0) ++gs->no_guess_with_objects;
    return;
  }
  ++gs->guesses_by_object[guess->obj_id];
  if (gm.success) {
    ++gs->successes;
    t->guess_err_sum[0] += gm.best_success.trans_m;
    t->guess_err_sum[1] += gm.best_success.rot_rad * 180 / M_PI;
  } else if (gm.present) {
    ++gs->failures;
    t->guess_err_sum[2] += gm.best.trans_m;
    t->guess_err_sum[3] += gm.best.rot_rad * 180 / M_PI;
  } else if (std::any_of(in.img->gts.begin(), in.img->gts.end(),
                         [&](const BopGt& g) { return g.obj_id == guess->obj_id; })) {
    ++gs->ignored_only;
  } else {
    ++gs->confusions;
    ++gs->confusions_by_object[guess->obj_id];
  }
}

// 2D boxes (PASCAL overlap) of one image.
void MatchBoxes(const ImageInput& in, const std::vector<const Detection2d*>& bs, const MeasureOptions& opt,
                Totals* t) {
  const std::vector<BopGt>& gts = in.img->gts;
  std::vector<double> scores;
  std::vector<std::vector<double>> err(bs.size());
  for (std::size_t i = 0; i < bs.size(); ++i) {
    scores.push_back(bs[i]->score);
    for (const BopGt& gt : gts) {
      const auto ext = BopBoxExtent(gt.bbox_visib);
      err[i].push_back(ext && gt.obj_id == bs[i]->category_id ? 1.0 - BoxIoU(bs[i]->bbox, *ext) : kInf);
    }
  }
  const std::vector<int> match = GreedyMatch(scores, err, 1.0 - opt.iou_threshold, true);
  for (std::size_t i = 0; i < bs.size(); ++i) {
    if (match[i] < 0) {
      ++t->box_fp;
      t->box_outcomes.push_back({bs[i]->score, false});
    } else if (in.valid[match[i]]) {
      ++t->box_tp;
      t->box_outcomes.push_back({bs[i]->score, true});
    }
  }
}

// Segments (masks of the 2D detections) vs GT visible masks (paper 004) of one image.
void MatchSegments(const BopReader& reader, const ImageInput& in, const std::vector<const Detection2d*>& bs,
                   const MeasureOptions& opt, Totals* t) {
  const std::vector<BopGt>& gts = in.img->gts;
  const int n_gt = static_cast<int>(gts.size());
  std::vector<const Detection2d*> segs;
  for (const Detection2d* d : bs)
    if (d->has_segmentation) segs.push_back(d);
  std::vector<cv::Mat> seg_masks;
  for (const Detection2d* d : segs) seg_masks.push_back(DecodeRle(d->segmentation) != 0);
  std::vector<std::vector<double>> cost(n_gt);
  for (int g = 0; g < n_gt; ++g) {
    if (segs.empty()) break;
    cv::Mat gm;
    try {
      gm = reader.LoadMaskVisib(*in.scene, in.im_id, gts[g].gt_id) != 0;
    } catch (const std::exception&) {
      gm = cv::Mat();  // no mask: the GT cannot be segmented
    }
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
    if (!in.valid[g]) continue;
    if (g2s[g] >= 0) {
      ++t->seg_total.tp;
      t->class_pairs.push_back({gts[g].obj_id, segs[g2s[g]]->category_id});
    } else {
      ++t->seg_total.fn;
    }
  }
  for (bool u : seg_used) t->seg_total.fp += !u;
}

// Frames between correct detections of one scene, added to the totals.
void AddFrameGaps(const std::vector<bool>& frame_correct, Totals* t) {
  if (frame_correct.size() < 2) return;
  t->any_video = true;
  const FrameGapHistogram h = FramesBetweenCorrect(frame_correct);
  for (const auto& [gap, n] : h.histogram) {
    t->gaps_total.histogram[gap] += n;
    t->gap_sum += double(gap) * n;
    t->gap_count += n;
  }
  t->gaps_total.correct_frames += h.correct_frames;
  t->gaps_total.leading += h.leading;
  t->gaps_total.trailing += h.trailing;
  t->gaps_total.max_gap = std::max(t->gaps_total.max_gap, h.max_gap);
}

// --------------------------------------------------------------------- the split

// Everything ComputeMeasures reads once per split, and the running totals.
class SplitScorer {
 public:
  SplitScorer(const BopReader& reader, const std::vector<PoseEstimate>& estimates,
              const std::vector<Detection2d>* boxes, const MeasureOptions& opt)
      : reader_(reader), boxes_(boxes), opt_(opt), models_(reader) {
    have_targets_file_ = std::filesystem::exists(reader.Root() / opt.targets_file);
    if (have_targets_file_) targets_ = ReadTargets(reader, opt.targets_file);
    // Knobs from scene_stats.json: per-scene files (what `testbed generate` writes) and the
    // legacy ROOT/scene_stats.json.
    scene_knobs_ = ReadLegacySceneKnobs(reader);
    for (const PoseEstimate& e : estimates) ests_by_image_[{e.scene_id, e.im_id}].push_back(&e);
    if (boxes)
      for (const Detection2d& d : *boxes) {
        boxes_by_image_[{d.scene_id, d.image_id}].push_back(&d);
        any_segments_ = any_segments_ || d.has_segmentation;
      }
    out_.per_visib_bin = EmptyBins(opt.visib_bin_edges);
    out_.per_distance_bin = EmptyBins(opt.distance_bin_edges);
    out_.per_clutter_bin = EmptyBins(opt.clutter_bin_edges);
  }

  void ScoreScene(const std::string& split, int scene_id) {
    const BopScene scene = reader_.LoadScene(split, scene_id);
    std::vector<bool> frame_correct;  // im_id order (scene.images is a sorted map)
    SceneStats stats;
    if (auto it = scene_knobs_.find(scene_id); it != scene_knobs_.end()) stats.knobs = it->second;
    ReadSceneStats(reader_, split, scene_id, &stats);
    for (const auto& [im_id, img] : scene.images)
      frame_correct.push_back(ScoreImage(scene, im_id, img, stats));
    AddFrameGaps(frame_correct, &t_);
  }

  MeasureScores Finish();

 private:
  ImageInput Input(const BopScene& scene, int im_id, const BopImage& img, const SceneStats& stats);
  // Returns whether a valid GT of the image is recalled (frames between detections).
  bool ScoreImage(const BopScene& scene, int im_id, const BopImage& img, const SceneStats& stats);
  void FinishTimes();

  const BopReader& reader_;
  const std::vector<Detection2d>* boxes_;
  const MeasureOptions& opt_;
  ModelCache models_;
  bool have_targets_file_ = false;
  std::map<ImageKey, std::map<int, int>> targets_;
  std::map<int, Knobs> scene_knobs_;
  std::map<ImageKey, std::vector<const PoseEstimate*>> ests_by_image_;
  std::map<ImageKey, std::vector<const Detection2d*>> boxes_by_image_;
  bool any_segments_ = false;
  MeasureScores out_;
  Totals t_;
};

ImageInput SplitScorer::Input(const BopScene& scene, int im_id, const BopImage& img, const SceneStats& stats) {
  ImageInput in;
  in.scene = &scene;
  in.im_id = im_id;
  in.img = &img;
  in.knobs = stats.knobs;
  if (auto f = stats.frames.find(im_id); f != stats.frames.end()) {
    const nlohmann::json& fj = *f->second;
    if (fj.contains("clutter") && fj["clutter"].is_number()) in.clutter = fj["clutter"].get<double>();
    if (fj.contains("camera_elevation_deg") && fj["camera_elevation_deg"].is_number())
      in.knobs["camera_elevation_deg"] = fj["camera_elevation_deg"];
  }
  const ImageKey key{scene.scene_id, im_id};
  // Targets of this image (computed when there is no targets file).
  std::map<int, int> inst;
  if (have_targets_file_) {
    auto t = targets_.find(key);
    if (t != targets_.end()) inst = t->second;
  } else {
    for (const BopGt& g : img.gts)
      if (g.has_info && g.visib_fract >= opt_.targets_visib_min) ++inst[g.obj_id];
  }
  in.valid = ValidGtMask(img, inst);
  for (bool v : in.valid) in.n_valid += v;
  in.ests = &Lookup(ests_by_image_, key);
  in.time_s = ImageTime(opt_, key, *in.ests, &t_.times_known);
  return in;
}

bool SplitScorer::ScoreImage(const BopScene& scene, int im_id, const BopImage& img, const SceneStats& stats) {
  ++out_.images;
  const ImageInput in = Input(scene, im_id, img, stats);
  out_.valid_gts += in.n_valid;
  out_.estimates += static_cast<int>(in.ests->size());
  if (in.time_s) t_.times.push_back(*in.time_s);
  TimedImage timed;
  timed.positives = in.n_valid;
  const std::size_t n_gt = img.gts.size();
  std::vector<bool> gt_correct(n_gt, false), gt_recognised(n_gt, false), gt_1cm(n_gt, false);
  MatchPoses(in, opt_, models_, &t_, &timed, &gt_correct, &gt_recognised, &gt_1cm);
  for (std::size_t g = 0; g < n_gt; ++g) t_.within_1cm_10deg += gt_1cm[g] && in.valid[g];
  // An image without estimates has no time in the results (no row) and no detections
  // to time: it adds only its positives. Budgets come from the known times.
  if (in.time_s) t_.timed_image_times.push_back(*in.time_s);
  t_.timed_images.push_back(std::move(timed));
  bool frame_ok = false;
  for (std::size_t g = 0; g < n_gt; ++g) frame_ok = frame_ok || (in.valid[g] && gt_correct[g]);
  CountBreakdowns(in, opt_, gt_correct, gt_recognised, &out_, &t_);
  ScoreGuess(in, opt_, models_, &out_.guess_stats, &t_);
  const PlaceImageOutcome place = AddPlaceImage(img, *in.ests, opt_.places, &t_.places);
  if (place.has_place)
    for (const auto& [k, v] : in.knobs) {
      t_.place_knob_matched[k].push_back({v, place.matched});
      t_.place_knob_localised[k].push_back({v, place.localised});
    }
  if (boxes_) {
    const std::vector<const Detection2d*>& bs = Lookup(boxes_by_image_, ImageKey{scene.scene_id, im_id});
    MatchBoxes(in, bs, opt_, &t_);
    if (any_segments_) MatchSegments(reader_, in, bs, opt_, &t_);
  }
  return frame_ok;
}

// Recall vs time budget and frames between detections.
void SplitScorer::FinishTimes() {
  if (t_.times_known && !t_.timed_image_times.empty()) {
    std::vector<double> sorted = t_.timed_image_times;
    std::sort(sorted.begin(), sorted.end());
    std::vector<double> budgets;
    for (int k = 1; k <= 20; ++k) {
      const std::size_t idx = std::min(sorted.size() - 1, (sorted.size() * k + 19) / 20 - 1);
      if (budgets.empty() || sorted[idx] > budgets.back()) budgets.push_back(sorted[idx]);
    }
    out_.recall_vs_budget = RecallPrecisionVsBudget(t_.timed_images, budgets);
  }
  if (t_.any_video) {
    t_.gaps_total.mean_gap = t_.gap_count > 0 ? t_.gap_sum / t_.gap_count : 0;
    out_.frame_gaps = t_.gaps_total;
  }
  if (t_.times_known && !t_.times.empty()) out_.time_per_image_s = Median(t_.times);
}

MeasureScores SplitScorer::Finish() {
  MeasureScores& out = out_;
  FinishTimes();
  out.recall = out.valid_gts > 0 ? double(t_.tp) / out.valid_gts : 0;
  out.precision = t_.tp + t_.fp > 0 ? double(t_.tp) / (t_.tp + t_.fp) : 0;
  out.pr_curve = PrecisionRecallCurve(t_.outcomes, out.valid_gts);
  out.auc = AreaUnderPr(out.pr_curve);
  out.recognition_rate = out.valid_gts > 0 ? double(t_.recognised) / out.valid_gts : 0;
  out.pose_1cm_10deg_rate = out.valid_gts > 0 ? double(t_.within_1cm_10deg) / out.valid_gts : 0;
  out.success_rate = out.images > 0 ? double(t_.successes) / out.images : 0;
  out.guess_score = out.images > 0 ? t_.guess_sum / out.images : 0;
  GuessStats& gs = out.guess_stats;
  if (gs.successes > 0) {
    gs.success_mean_trans_m = t_.guess_err_sum[0] / gs.successes;
    gs.success_mean_rot_deg = t_.guess_err_sum[1] / gs.successes;
  }
  if (gs.failures > 0) {
    gs.failure_mean_trans_m = t_.guess_err_sum[2] / gs.failures;
    gs.failure_mean_rot_deg = t_.guess_err_sum[3] / gs.failures;
  }
  if (boxes_) {
    out.detection_rate = out.valid_gts > 0 ? double(t_.box_tp) / out.valid_gts : 0;
    out.fppi = out.images > 0 ? double(t_.box_fp) / out.images : 0;
    if (t_.box_tp + t_.box_fp > 0) out.box_precision = double(t_.box_tp) / (t_.box_tp + t_.box_fp);
    std::stable_sort(t_.box_outcomes.begin(), t_.box_outcomes.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    int ctp = 0, cfp = 0;
    for (const auto& [score, ok] : t_.box_outcomes) {
      (ok ? ctp : cfp) += 1;
      out.fppi_curve.push_back({score, out.images > 0 ? double(cfp) / out.images : 0,
                                out.valid_gts > 0 ? double(ctp) / out.valid_gts : 0});
    }
  }
  if (!t_.any_clutter) out.per_clutter_bin.clear();
  if (any_segments_) {
    out.segmentation = t_.seg_total;
    out.classification = ClassificationAccuracy(t_.class_pairs);
  }
  for (const auto& [k, obs] : t_.knob_obs) out.per_knob.push_back(KnobFromObservations(k, obs, opt_));
  out.places = FinishPlaces(t_.places, opt_.places);
  for (const auto& [k, obs] : t_.place_knob_matched) {
    const KnobBreakdown matched = KnobFromObservations(k, obs, opt_);
    const KnobBreakdown localised = KnobFromObservations(k, t_.place_knob_localised.at(k), opt_);
    MeasureScores::PlaceKnobBreakdown pk;
    pk.knob = k;
    for (const auto& [value, g] : matched.by_value) pk.by_value[value] = {g.gts, g.correct, 0};
    for (const auto& [value, g] : localised.by_value) pk.by_value[value].localised = g.correct;
    out.place_per_knob.push_back(std::move(pk));
  }
  return out;
}

}  // namespace

MeasureScores ComputeMeasures(const BopReader& reader, const std::string& split,
                              const std::vector<PoseEstimate>& estimates,
                              const std::vector<Detection2d>* boxes, const MeasureOptions& opt) {
  SplitScorer scorer(reader, estimates, boxes, opt);
  for (int scene_id : opt.scenes.empty() ? reader.Scenes(split) : opt.scenes) scorer.ScoreScene(split, scene_id);
  return scorer.Finish();
}

}  // namespace testbed
