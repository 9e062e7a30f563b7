#include "eval/scores_json.h"

#include <algorithm>
#include <cstdio>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "eval/dataset_scoring.h"
#include "eval/score_registry.h"

namespace testbed {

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

// Top-level scores: what the registry lists, as its value functions give them.
void AddScores(const Bop19Scores& bop, const MeasureScores& m, nlohmann::json* j) {
  for (const ScoreInfo& s : ScoreRegistry()) {
    if (!s.value) continue;
    if (const std::optional<double> v = s.value(bop, m)) (*j)[s.key] = *v;
  }
  (*j)["images"] = m.images;
}

nlohmann::json SegmentationJson(const SegmentationConfusion& s) {
  return {{"tp", s.tp}, {"fn", s.fn}, {"fp", s.fp}};
}

nlohmann::json ClassificationJson(const ClassificationScores& c) {
  nlohmann::json pc = nlohmann::json::object(), cm = nlohmann::json::object();
  for (const auto& [id, k] : c.per_class)
    pc[std::to_string(id)] = {{"samples", k.samples}, {"correct", k.correct}, {"accuracy", k.accuracy}};
  for (const auto& [t, row] : c.confusion)
    for (const auto& [p, n] : row) cm[std::to_string(t)][std::to_string(p)] = n;
  return {{"overall_accuracy", c.overall_accuracy}, {"samples", c.samples}, {"per_class", pc}, {"confusion", cm}};
}

nlohmann::json BudgetCurveJson(const std::vector<BudgetPoint>& points) {
  nlohmann::json curve = nlohmann::json::array();
  for (const BudgetPoint& b : points)
    curve.push_back({{"budget_s", b.budget_s}, {"detections", b.detections}, {"correct", b.correct},
                     {"recall", b.recall}, {"precision", b.precision}});
  return curve;
}

nlohmann::json FrameGapsJson(const FrameGapHistogram& g) {
  nlohmann::json hist = nlohmann::json::object();
  for (const auto& [gap, n] : g.histogram) hist[std::to_string(gap)] = n;
  return {{"histogram", hist}, {"correct_frames", g.correct_frames}, {"leading", g.leading},
          {"trailing", g.trailing}, {"max_gap", g.max_gap}, {"mean_gap", g.mean_gap}};
}

nlohmann::json CountsById(const std::map<int, int>& counts) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [id, n] : counts) out[std::to_string(id)] = n;
  return out;
}

nlohmann::json GuessStatsJson(const GuessStats& g) {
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
  gj["guesses_by_object"] = CountsById(g.guesses_by_object);
  gj["confusions_by_object"] = CountsById(g.confusions_by_object);
  return gj;
}

nlohmann::json CountsJson(const Bop19Scores& bop, const MeasureScores& m) {
  return {{"valid_gts", m.valid_gts},
          {"estimates", m.estimates},
          {"bop19_images_with_targets", bop.images},
          {"bop19_targets", bop.targets},
          {"bop19_estimates_used", bop.estimates_used}};
}

// Definitions of the registry's scores (in_definitions) and of the sections that are not
// scores.
nlohmann::json DefinitionsJson() {
  nlohmann::json d = {
      {"guess_stats", "paper 003's top guess per image, one class each: no_guess, successes (as success_rate), failures (object has a valid GT, none within bounds), ignored_only (its GTs all below the visibility minimum), confusions (object has no GT in the image); mean e_t (m) and e_a (deg) of successes and of failures (best instance and symmetry); per guessed obj_id guesses and confusions"},
      {"recall_vs_time_budget", "recall / precision counting only images finished within each budget (budgets: image-time quantiles k/20)"},
      {"frames_between_detections", "over each scene's images in im_id order: histogram of runs of frames without a recalled valid GT between frames with one"}};
  for (const ScoreInfo& s : ScoreRegistry())
    if (s.in_definitions) d[s.key] = s.description;
  return d;
}

void MergeInto(const nlohmann::json& from, nlohmann::json* to) {
  for (auto& kv : from.items()) (*to)[kv.key()] = kv.value();
}

std::string BinLabel(double a, double b, const char* unit) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.2f-%.2f%s", a, b, unit);
  return buf;
}

nlohmann::json ObjectBreakdownJson(const Bop19Scores& bop, const MeasureScores& m) {
  nlohmann::json by_obj = nlohmann::json::object();
  for (const auto& [id, g] : m.per_object) by_obj[std::to_string(id)] = GroupJson(g);
  for (const auto& [id, r] : bop.per_object) {
    if (r.targets == 0) continue;
    MergeInto(ArJson(r, bop.has_vsd), &by_obj[std::to_string(id)]);
  }
  return by_obj;
}

nlohmann::json VisibilityBreakdownJson(const Bop19Scores& bop, const MeasureScores& m) {
  nlohmann::json vis = nlohmann::json::object();
  for (std::size_t i = 0; i < m.per_visib_bin.size(); ++i) {
    const BinRecall& b = m.per_visib_bin[i];
    nlohmann::json o = GroupJson(b.recall);
    o["min"] = b.min;
    o["max"] = std::min(b.max, 1.0);
    const bool have_bop = i < bop.per_visib_bin.size();
    if (have_bop) MergeInto(ArJson(bop.per_visib_bin[i].recall, bop.has_vsd), &o);
    if (b.recall.gts > 0 || (have_bop && bop.per_visib_bin[i].recall.targets > 0))
      vis[BinLabel(b.min, std::min(b.max, 1.0), "")] = o;
  }
  return vis;
}

nlohmann::json DistanceBreakdownJson(const MeasureScores& m) {
  nlohmann::json dist = nlohmann::json::object();
  for (const BinRecall& b : m.per_distance_bin) {
    if (b.recall.gts == 0) continue;
    nlohmann::json o = GroupJson(b.recall);
    o["min"] = b.min;
    o["max"] = b.max;
    char open_end[32];
    std::snprintf(open_end, sizeof(open_end), "%.2f+ m", b.min);
    dist[b.max > 1e8 ? std::string(open_end) : BinLabel(b.min, b.max, " m")] = o;
  }
  return dist;
}

nlohmann::json ClutterBreakdownJson(const MeasureScores& m) {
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
  return cl;
}

nlohmann::json KnobBreakdownJson(const std::vector<KnobBreakdown>& knobs) {
  nlohmann::json k = nlohmann::json::object();
  for (const KnobBreakdown& kb : knobs) {
    nlohmann::json v = nlohmann::json::object();
    for (const auto& [val, g] : kb.by_value) v[val] = GroupJson(g);
    k[kb.knob] = v;
  }
  return k;
}

// Paper 001's Table II: one row per GT place (poster obj_id).
nlohmann::json PlaceBreakdownJson(const PlaceScores& p) {
  nlohmann::json pl = nlohmann::json::object();
  for (const auto& [place, g] : p.by_place) {
    nlohmann::json o = {{"images", g.images},
                        {"estimated", g.estimated},
                        {"localised", g.localised},
                        {"matched_rate", g.matched_rate},
                        {"localisation_rate", g.localisation_rate},
                        {"precise_rate", g.precise_rate}};
    if (g.median_position_error_m) o["median_position_error_m"] = *g.median_position_error_m;
    if (g.median_angle_error_deg) o["median_angle_error_deg"] = *g.median_angle_error_deg;
    if (g.mean_right_place_score) o["mean_right_place_score"] = *g.mean_right_place_score;
    if (g.mean_time_s) o["mean_time_s"] = *g.mean_time_s;
    pl[std::to_string(place)] = o;
  }
  return pl;
}

// Paper 001's place measure by knob value: {KNOB: {VALUE: {images, matched_rate,
// localisation_rate}}}.
nlohmann::json PlaceKnobBreakdownJson(const std::vector<MeasureScores::PlaceKnobBreakdown>& knobs) {
  nlohmann::json k = nlohmann::json::object();
  for (const auto& kb : knobs) {
    nlohmann::json v = nlohmann::json::object();
    for (const auto& [val, r] : kb.by_value)
      v[val] = {{"images", r.images},
                {"matched_rate", r.images ? double(r.matched) / r.images : 0.0},
                {"localisation_rate", r.images ? double(r.localised) / r.images : 0.0}};
    k[kb.knob] = v;
  }
  return k;
}

nlohmann::json BreakdownsJson(const Bop19Scores& bop, const MeasureScores& m) {
  nlohmann::json b = {{"object", ObjectBreakdownJson(bop, m)},
                      {"visibility", VisibilityBreakdownJson(bop, m)},
                      {"distance", DistanceBreakdownJson(m)}};
  if (!m.per_clutter_bin.empty()) b["clutter"] = ClutterBreakdownJson(m);
  if (!m.per_knob.empty()) b["knobs"] = KnobBreakdownJson(m.per_knob);
  if (m.places && !m.places->by_place.empty()) b["places"] = PlaceBreakdownJson(*m.places);
  if (!m.place_per_knob.empty()) b["place_knobs"] = PlaceKnobBreakdownJson(m.place_per_knob);
  return b;
}

// Curves, thinned to at most 200 points (the last point always kept).
bool KeepCurvePoint(std::size_t n, std::size_t i) {
  return n <= 200 || i + 1 == n || i % ((n + 199) / 200) == 0;
}

nlohmann::json PrCurveJson(const std::vector<PrPoint>& curve) {
  nlohmann::json pr = nlohmann::json::array();
  for (std::size_t i = 0; i < curve.size(); ++i)
    if (KeepCurvePoint(curve.size(), i))
      pr.push_back({{"recall", curve[i].recall}, {"precision", curve[i].precision}, {"score", curve[i].score}});
  return pr;
}

nlohmann::json FppiCurveJson(const std::vector<MeasureScores::FppiPoint>& curve) {
  nlohmann::json fc = nlohmann::json::array();
  for (std::size_t i = 0; i < curve.size(); ++i)
    if (KeepCurvePoint(curve.size(), i))
      fc.push_back({{"fppi", curve[i].fppi}, {"detection_rate", curve[i].detection_rate},
                    {"score", curve[i].score}});
  return fc;
}

nlohmann::json ParseScoresObject(const std::string& text, const std::string& name) {
  try {
    nlohmann::json j = nlohmann::json::parse(text);
    if (!j.is_object()) throw std::invalid_argument(name + ": expected a JSON object");
    return j;
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument(name + ": invalid JSON: " + e.what());
  }
}

// A baseline of the same kind of run: every gated score of this run, as a number, and the
// same dataset identity when both name one.
void CheckBaselineMatches(const nlohmann::json& s, const nlohmann::json& b, const std::string& name) {
  for (const std::string& k : GatedScoreKeys()) {
    // Scores the baseline has and this run lacks (VSD under --no-vsd) are skipped.
    if (!s.contains(k)) continue;
    if (!b.contains(k)) {
      throw std::invalid_argument(name + ": /" + k +
                                  ": missing (a baseline is the SCORES.json of the same kind of run)");
    }
    if (!b.at(k).is_number()) {
      throw std::invalid_argument(name + ": /" + k + ": expected a number, got " +
                                  std::string(b.at(k).type_name()));
    }
    if (!s.at(k).is_number()) throw std::invalid_argument("scores: /" + k + ": expected a number");
  }
  if (s.contains("dataset_identity") && b.contains("dataset_identity") &&
      s.at("dataset_identity") != b.at("dataset_identity")) {
    throw std::invalid_argument(name + ": /dataset_identity: scores of another dataset (" +
                                b.at("dataset_identity").dump() + ", this run " +
                                s.at("dataset_identity").dump() + ")");
  }
}

}  // namespace

std::string FormatScoresJson(const Bop19Scores& bop, const MeasureScores& m) {
  nlohmann::json j;
  AddScores(bop, m, &j);
  if (m.segmentation) j["segmentation"] = SegmentationJson(*m.segmentation);
  if (m.classification) j["classification"] = ClassificationJson(*m.classification);
  if (!m.recall_vs_budget.empty()) j["recall_vs_time_budget"] = BudgetCurveJson(m.recall_vs_budget);
  if (m.frame_gaps) j["frames_between_detections"] = FrameGapsJson(*m.frame_gaps);
  j["guess_stats"] = GuessStatsJson(m.guess_stats);
  j["counts"] = CountsJson(bop, m);
  j["definitions"] = DefinitionsJson();
  j["breakdowns"] = BreakdownsJson(bop, m);
  j["pr_curve"] = PrCurveJson(m.pr_curve);
  if (m.detection_rate) j["fppi_curve"] = FppiCurveJson(m.fppi_curve);
  return j.dump(2);
}

std::vector<std::string> RegressionsAgainstBaseline(const std::string& scores_json,
                                                    const std::string& baseline_json, double tol,
                                                    const std::string& baseline_name) {
  const nlohmann::json s = ParseScoresObject(scores_json, "scores");
  const nlohmann::json b = ParseScoresObject(baseline_json, baseline_name);
  CheckBaselineMatches(s, b, baseline_name);
  std::vector<std::string> out;
  char buf[256];
  for (auto it = b.begin(); it != b.end(); ++it) {
    const std::string& k = it.key();
    const ScoreInfo* info = FindScore(k);
    if (!info || !info->gated) continue;
    if (!it.value().is_number() || !s.contains(k) || !s.at(k).is_number()) continue;
    const double bv = it.value().get<double>(), sv = s.at(k).get<double>();
    if (info->direction == ScoreDirection::kHigherIsBetter && sv < bv - tol) {
      std::snprintf(buf, sizeof(buf), "%s %.4f < baseline %.4f - %.4f", k.c_str(), sv, bv, tol);
      out.push_back(buf);
    } else if (info->direction == ScoreDirection::kLowerIsBetter && sv > bv + tol) {
      std::snprintf(buf, sizeof(buf), "%s %.4f > baseline %.4f + %.4f", k.c_str(), sv, bv, tol);
      out.push_back(buf);
    }
  }
  return out;
}

}  // namespace testbed
