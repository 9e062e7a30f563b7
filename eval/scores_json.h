#pragma once
// The SCORES.json writer and the regression gate of `eval --baseline`: FormatScoresJson
// joins MeasureScores (eval/dataset_scoring.h) and Bop19Scores (eval/bop_scoring.h) into
// SCORES.json text under DESIGN.md's names, its top-level scores as the score registry
// (eval/score_registry.h) lists them; RegressionsAgainstBaseline compares two such texts
// on the registry's gated scores.
#include <string>
#include <vector>

namespace testbed {

struct Bop19Scores;
struct MeasureScores;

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
// recall (and BOP ARs for object / visibility); with paper 001's places also places
// {"OBJ_ID": Table II's row} and place_knobs {KNOB: {VALUE: {images, matched_rate,
// localisation_rate}}} over the images showing a place. Keys sorted, 2-space indent.
std::string FormatScoresJson(const Bop19Scores& bop, const MeasureScores& m);

// The regression gate over the registry's gated scores (ScoreInfo::gated: every score
// with a direction but the times): higher-is-better scores fail when score < baseline -
// tolerance, lower-is-better ones (fppi) when score > baseline + tolerance; time and counts
// are not gated. A baseline must be scores of the same kind of run: every gated score of
// `scores_json` must be a number in it (a baseline's extra scores, such as VSD when this
// run used --no-vsd, are skipped), and when both carry a "dataset_identity" (the
// scored dataset's run_identity.json) they must be equal. Returns one line per failure
// ("recall 0.7000 < baseline 0.9000 - 0.0200"). Throws std::invalid_argument naming
// `baseline_name` and the field on malformed JSON, a missing or non-numeric gated score
// ("b.json: /recall: missing (a baseline is the SCORES.json of the same kind of run)") or
// another dataset.
std::vector<std::string> RegressionsAgainstBaseline(const std::string& scores_json,
                                                    const std::string& baseline_json,
                                                    double tolerance,
                                                    const std::string& baseline_name = "baseline");

}  // namespace testbed
