#pragma once
// The score registry: one line per top-level score of SCORES.json (key, label, unit,
// rate or not, direction, description), and the one place that says which scores the
// regression gate compares, which the report shows and which an optimiser may take as
// its objective. Measures (eval/measures.h), the SCORES.json writer and gate
// (eval/scores_json.h), the report pages and the commands read it instead of keeping
// lists of their own.
//
// Adding a metric: compute it (one function, in MeasureScores or Bop19Scores), then add
// one line to kScores in score_registry.cc with a `value` function that reads it; the
// writer emits it, the gate compares it (when `gated`), the report shows it (when
// `headline`).
//
//   for (const ScoreInfo& s : ScoreRegistry()) ...            // registry order
//   const ScoreInfo* s = FindScore("fppi");                   // nullptr: not a score
//   ScoreLabel("success_rate") == "success rate";
#include <optional>
#include <string>
#include <vector>

namespace testbed {

struct Bop19Scores;
struct MeasureScores;

enum class ScoreDirection { kHigherIsBetter, kLowerIsBetter, kNone };

struct ScoreInfo {
  const char* key;    // SCORES.json top-level key (DESIGN.md names)
  const char* label;  // short human label (report headline, tables, plot axes)
  const char* unit;   // "" for rates and counts, "s", "1/image"
  bool rate;          // a rate in [0, 1] (axes fixed to [0, 1])
  bool count;         // an integer count (printed without decimals)
  ScoreDirection direction;
  bool headline;      // shown in the report's headline, the runs / sweep tables
  bool gated;         // compared by the regression gate (RegressionsAgainstBaseline)
  int bin_plot;       // position (1..) among the measures plotted over breakdown bins; 0: not
  // One line on what it measures; written to SCORES.json "definitions" when
  // `in_definitions`.
  const char* description;
  bool in_definitions;
  // The value in a result (absent: the score does not apply); nullptr when the writer
  // emits the key itself (images: an integer).
  std::optional<double> (*value)(const Bop19Scores&, const MeasureScores&);
};

// Every score, in headline order (the report's order of headline tiles, table columns and
// breakdown measures).
const std::vector<ScoreInfo>& ScoreRegistry();
// nullptr when `key` is not a registered score.
const ScoreInfo* FindScore(const std::string& key);

// The label of a registered score, else the key itself.
std::string ScoreLabel(const std::string& key);
// A registered rate in [0, 1].
bool IsRateScore(const std::string& key);
// Lower is better: a registered score's direction; for other (flattened) keys such as
// "detector_stats.refine_time_s", true when the key names a time.
bool ScoreLowerIsBetter(const std::string& key);

// Keys of the headline scores (registry order), e.g. for a table of runs.
std::vector<std::string> HeadlineScoreKeys();
// Headline scores with a direction: what a sweep or an optimiser may take as its score
// (all headline scores but the count `images`).
std::vector<std::string> ObjectiveScoreKeys();
// The scores the regression gate compares (registry order), e.g. for `eval --help`.
std::vector<std::string> GatedScoreKeys();
// The rates plotted over breakdown bins and sweep knobs, in their plot order.
std::vector<std::string> BinPlotScoreKeys();

}  // namespace testbed
