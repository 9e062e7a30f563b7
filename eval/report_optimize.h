#pragma once
// The HTML page of a parameter-optimisation study (`testbed optimize init --dir DIR`;
// DIR/study.json names the study and its experiment database): paper 003's Figure 4.3
// and the table a person picks the parameter set from.
//
// Page (DIR/report/index.html, self-contained like eval/report.h's pages):
//   cards     best objective and its set, experiments done, invalid, queued / running
//   plots     (a) the objective of every experiment vs the experiment number (runs in the
//             order they finished, as the thesis numbers them), points plus the running
//             best; (b) the histogram of the objectives; then the objective vs each
//             numeric parameter that varies over the study's done sets
//   tables    the best sets (objective, parameters that differ from the detector's
//             defaults, the runs' key detector statistics: detector_stats keys holding
//             means and times, e.g. mean correspondences / inliers, and time per image),
//             and the invalid sets with their reasons
//
//   if (IsOptimizeStudyDir("out/study")) WriteOptimizeReport("out/study");
#include <filesystem>

#include <nlohmann/json.hpp>

#include "eval/report.h"

namespace testbed {

// DIR/study.json exists and says "kind": "optimize_study".
bool IsOptimizeStudyDir(const std::filesystem::path& dir);

// Writes the page. Throws std::runtime_error naming the file and field on a malformed
// study.json, ExperimentDbError when the database or the study is missing;
// std::invalid_argument on bad options. options.dataset_dir, results_file, split and
// overlays do not apply (a study page has no overlays).
ReportSummary WriteOptimizeReport(const std::filesystem::path& study_dir, const ReportOptions& options = {});

// The keys of a parameter set `params` whose value differs from `defaults` (or that
// `defaults` lacks): how the page, `optimize status` and `runs params` show a set.
nlohmann::json ParamsDiff(const nlohmann::json& params, const nlohmann::json& defaults);

}  // namespace testbed
