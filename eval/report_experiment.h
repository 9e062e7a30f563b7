#pragma once
// The report page of a `testbed experiment` folder (DIR/experiment.json, written by
// tools/cmd_experiment.cc): one self-contained DIR/report/index.html with the experiment's
// title, paper section, description and the paper's own figures (claim), the table of arms
// x columns (mean +- std over the runs, [min, max], runs), the ratios, and per column a
// Vega-Lite chart of the arms' means with min-max bars and one dot per run; each run folder
// is a bench folder with its own `testbed report`.
//
//   if (IsExperimentDir(dir)) WriteExperimentReport(dir);
#include <filesystem>
#include <string>

#include "eval/report.h"

namespace testbed {

bool IsExperimentDir(const std::filesystem::path& dir);  // DIR/experiment.json exists
// A column value as text by its experiment-file format: percent (0.967 -> "96.7 %"),
// seconds ("174 ms", "2.31 s"), millimetres (metres shown in mm: 0.00165 -> "1.65 mm"),
// count (integers as is, means with one decimal), number (3 decimals or 3 digits).
std::string FormatExperimentValue(const std::string& format, double v);
// The formats above, for validating experiment files.
bool IsExperimentFormat(const std::string& format);
// Returns the page's path. Throws std::runtime_error naming experiment.json and the field
// on a malformed file, or the missing Vega scripts (report.h FindVegaScripts).
std::filesystem::path WriteExperimentReport(const std::filesystem::path& dir, const ReportOptions& options = {});

}  // namespace testbed
