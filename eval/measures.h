#pragma once
// The papers' measures beside BOP19 AR, in three layers (include this header for all of
// them, or the one you need):
//   eval/measure_functions.h  pure functions (IoU, matching, PR curve, guess score, ...);
//   eval/dataset_scoring.h    ComputeMeasures: a BOP split's results scored into
//                             MeasureScores with breakdowns (the definitions live there);
//   eval/scores_json.h        FormatScoresJson (SCORES.json) and the `eval --baseline`
//                             gate, RegressionsAgainstBaseline;
// and eval/score_registry.h, the one list of SCORES.json's scores.
#include "eval/dataset_scoring.h"
#include "eval/measure_functions.h"
#include "eval/score_registry.h"
#include "eval/scores_json.h"
