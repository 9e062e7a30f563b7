#include "eval/score_registry.h"

#include <algorithm>

#include "eval/bop_scoring.h"
#include "eval/dataset_scoring.h"

namespace testbed {
namespace {

using D = ScoreDirection;
using B = Bop19Scores;
using M = MeasureScores;
using V = std::optional<double>;

constexpr D kUp = D::kHigherIsBetter;
constexpr D kDown = D::kLowerIsBetter;

// key, label, unit, rate, count, direction, headline, gated, bin_plot, description,
// in_definitions, value.
const std::vector<ScoreInfo> kScores = {
    {"bop19_average_recall", "BOP19 AR", "", true, false, kUp, true, true, 1,
     "BOP19 Average Recall: mean of AR VSD (when computed), AR MSSD and AR MSPD", false,
     [](const B& b, const M&) -> V { return b.bop19_average_recall; }},
    {"bop19_average_recall_vsd", "AR VSD", "", true, false, kUp, true, true, 0,
     "BOP19 recall of the Visible Surface Discrepancy over its thresholds (absent without VSD)",
     false, [](const B& b, const M&) -> V {
       return b.has_vsd ? V(b.bop19_average_recall_vsd) : std::nullopt;
     }},
    {"bop19_average_recall_mssd", "AR MSSD", "", true, false, kUp, true, true, 0,
     "BOP19 recall of the Maximum Symmetry-aware Surface Distance over its thresholds", false,
     [](const B& b, const M&) -> V { return b.bop19_average_recall_mssd; }},
    {"bop19_average_recall_mspd", "AR MSPD", "", true, false, kUp, true, true, 0,
     "BOP19 recall of the Maximum Symmetry-aware Projection Distance over its thresholds", false,
     [](const B& b, const M&) -> V { return b.bop19_average_recall_mspd; }},
    {"success_rate", "success rate", "", true, false, kUp, true, true, 4,
     "images whose top guess is within 3 cm and 20 deg of a valid GT / images", true,
     [](const B&, const M& m) -> V { return m.success_rate; }},
    {"guess_score", "guess score", "", true, false, kUp, true, true, 0,
     "mean per-image u of paper 003 (t_max 3 cm, a_max pi/9)", true,
     [](const B&, const M& m) -> V { return m.guess_score; }},
    {"recognition_rate", "recognition rate", "", true, false, kUp, true, true, 3,
     "valid GTs matched within 7.5 deg and 5 mm / valid GTs", true,
     [](const B&, const M& m) -> V { return m.recognition_rate; }},
    {"pose_1cm_10deg_rate", "6D within 1 cm / 10 deg", "", true, false, kUp, false, false, 0,
     "valid GTs matched within 10 deg and 1 cm / valid GTs (paper 000)", true,
     [](const B&, const M& m) -> V { return m.pose_1cm_10deg_rate; }},
    {"detection_rate", "detection rate", "", true, false, kUp, true, true, 5,
     "valid GTs with a 2D box of IoU >= 0.5 vs bbox_visib / valid GTs", true,
     [](const B&, const M& m) -> V { return m.detection_rate; }},
    {"precision", "precision", "", true, false, kUp, true, true, 6,
     "correct estimates / (correct + unmatched)", true,
     [](const B&, const M& m) -> V { return m.precision; }},
    {"recall", "recall", "", true, false, kUp, true, true, 2,
     "valid GTs with ADD(-S) < 0.1 diameter (greedy by score) / valid GTs", true,
     [](const B&, const M& m) -> V { return m.recall; }},
    {"fppi", "FPPI", "1/image", false, false, kDown, true, true, 0,
     "2D boxes matching no GT / images", true, [](const B&, const M& m) -> V { return m.fppi; }},
    {"auc", "AUC", "", true, false, kUp, true, true, 0,
     "all-point interpolated area under the pose precision-recall curve", true,
     [](const B&, const M& m) -> V { return m.auc; }},
    {"segmentation_accuracy", "segmentation acc.", "", true, false, kUp, true, true, 0,
     "TP / (TP + FN + FP): 2D detection masks vs GT mask_visib, IoU >= 0.5 (only with masks)", true,
     [](const B&, const M& m) -> V {
       return m.segmentation ? V(m.segmentation->Accuracy()) : std::nullopt;
     }},
    {"classification_accuracy", "classification acc.", "", true, false, kUp, true, true, 0,
     "mean over GT classes of correct labels among segmented valid GTs (only with masks)", true,
     [](const B&, const M& m) -> V {
       return m.classification ? V(m.classification->mean_class_accuracy) : std::nullopt;
     }},
    // Paper 001 (issue 13): place localisation, only when the images show places.
    {"place_localisation_rate", "place localisation", "", true, false, kUp, false, false, 0,
     "images localised at their place (the most visible poster) within 10 cm and 10 deg / images showing a place",
     true, [](const B&, const M& m) -> V { return m.places ? V(m.places->localisation_rate) : std::nullopt; }},
    {"box_precision", "box precision", "", true, false, kUp, false, false, 0,
     "2D boxes matching a valid GT of their object (IoU >= 0.5) / boxes not matching an ignored GT (paper 001's "
     "recognition rate)", true,
     [](const B&, const M& m) -> V { return m.box_precision; }},
    {"place_matched_rate", "place matched", "", true, false, kUp, false, false, 0,
     "images showing a place with any place estimate / images showing a place (Table I's % matched)", true,
     [](const B&, const M& m) -> V { return m.places ? V(m.places->matched_rate) : std::nullopt; }},
    {"place_precise_rate", "place localisation within 2 cm, 2 deg", "", true, false, kUp, false, false, 0,
     "images localised at their place within 2 cm and 2 deg / images showing a place (paper 001 Fig. 8's accuracy)",
     true, [](const B&, const M& m) -> V { return m.places ? V(m.places->precise_rate) : std::nullopt; }},
    {"place_position_error_m", "place position error (median)", "m", false, false, kDown, false, false, 0,
     "median camera-position error of the estimates naming the right place, metres", true,
     [](const B&, const M& m) -> V { return m.places ? m.places->median_position_error_m : std::nullopt; }},
    {"place_angle_error_deg", "place angle error (median)", "deg", false, false, kDown, false, false, 0,
     "median camera-rotation error of the estimates naming the right place, degrees", true,
     [](const B&, const M& m) -> V { return m.places ? m.places->median_angle_error_deg : std::nullopt; }},
    {"time_per_image_s", "time / image (median)", "s", false, false, kDown, true, false, 0,
     "median seconds per image", true, [](const B&, const M& m) -> V { return m.time_per_image_s; }},
    {"images", "images", "", false, true, D::kNone, true, false, 0, "images of the split", false,
     nullptr},
    {"bop19_average_time_per_image", "BOP19 time / image (mean)", "s", false, false, kDown, false,
     false, 0, "mean seconds per image of the BOP results' time column (absent when unknown)", false,
     [](const B& b, const M&) -> V {
       return b.average_time_per_image_s >= 0 ? V(b.average_time_per_image_s) : std::nullopt;
     }},
};

}  // namespace

const std::vector<ScoreInfo>& ScoreRegistry() { return kScores; }

const ScoreInfo* FindScore(const std::string& key) {
  for (const ScoreInfo& s : kScores)
    if (key == s.key) return &s;
  return nullptr;
}

std::string ScoreLabel(const std::string& key) {
  const ScoreInfo* s = FindScore(key);
  return s ? s->label : key;
}

bool IsRateScore(const std::string& key) {
  const ScoreInfo* s = FindScore(key);
  return s && s->rate;
}

bool ScoreLowerIsBetter(const std::string& key) {
  if (const ScoreInfo* s = FindScore(key)) return s->direction == ScoreDirection::kLowerIsBetter;
  return key.find("time") != std::string::npos;
}

std::vector<std::string> HeadlineScoreKeys() {
  std::vector<std::string> out;
  for (const ScoreInfo& s : kScores)
    if (s.headline) out.push_back(s.key);
  return out;
}

std::vector<std::string> ObjectiveScoreKeys() {
  std::vector<std::string> out;
  for (const ScoreInfo& s : kScores)
    if (s.headline && s.direction != ScoreDirection::kNone) out.push_back(s.key);
  return out;
}

std::vector<std::string> GatedScoreKeys() {
  std::vector<std::string> out;
  for (const ScoreInfo& s : kScores)
    if (s.gated) out.push_back(s.key);
  return out;
}

std::vector<std::string> BinPlotScoreKeys() {
  std::vector<const ScoreInfo*> plotted;
  for (const ScoreInfo& s : kScores)
    if (s.bin_plot > 0) plotted.push_back(&s);
  std::stable_sort(plotted.begin(), plotted.end(),
                   [](const ScoreInfo* a, const ScoreInfo* b) { return a->bin_plot < b->bin_plot; });
  std::vector<std::string> out;
  for (const ScoreInfo* s : plotted) out.push_back(s->key);
  return out;
}

}  // namespace testbed
