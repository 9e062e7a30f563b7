#pragma once
// The external adapter: any program that reads a BOP dataset and writes BOP results.
// Not a per-capture Detector: it runs once over a dataset on disk, and the command
// (tools/cmd_detect.cc, tools/cmd_bench.cc) then reads the files it wrote with
// eval/results_io.h, exactly as it would read any other method's submission.
//
// Params (registered as detector "external"):
//   command        required: shell command template; placeholders {dataset}, {out_csv},
//                  {out_dir}, {split} are replaced by single-quoted, shell-escaped values,
//                  one shell word each even inside the template's own quotes ("{dataset}"),
//                  e.g. "python3 my_det.py --bop {dataset} --out {out_csv}"
//   results        optional: where the program writes the pose CSV (same placeholders,
//                  unquoted); default "{out_csv}"
//   detections_2d  optional: where it writes BOP 2D detection JSON; default none
//   timeout_s      wall-time limit (default 3600): the program runs in its own process
//                  group, killed (TERM, then KILL) when it is reached, and when the
//                  testbed gets SIGINT / SIGTERM (which is then raised again)
//
//   DetectorParams p = ParseDetectorParams("external", R"({"command": "prog {dataset} {out_csv}"})");
//   ExternalRun run = RunExternalDetector(p, dataset_dir, "test", out_csv);
//   auto estimates = ReadPoseResults(run.results_csv);
#include <filesystem>
#include <optional>
#include <string>

#include "detectors/detector_params.h"

namespace testbed {

const std::vector<ParamSpec>& ExternalParamSpecs();

// 'it'"'"'s' style single quoting for /bin/sh.
std::string ShellQuote(const std::string& s);

struct ExternalRun {
  std::string command;  // as run
  int exit_code = 0;
  double seconds = 0;   // wall time of the whole program
  std::filesystem::path results_csv;
  std::optional<std::filesystem::path> detections_2d;  // when declared and present
};

// The command line for a dataset / output pair (no side effects).
std::string ExternalCommandLine(const DetectorParams& params, const std::filesystem::path& dataset,
                                const std::string& split, const std::filesystem::path& out_csv);

// Runs the program through /bin/sh in its own process group. Throws std::runtime_error
// naming the command when it exits non-zero, runs past timeout_s or does not write its
// results file.
ExternalRun RunExternalDetector(const DetectorParams& params, const std::filesystem::path& dataset,
                                const std::string& split, const std::filesystem::path& out_csv);

}  // namespace testbed
