// testbed report DIR: the HTML report of a bench / sweep / eval output folder (eval/report.h).
//
//   testbed report out/bench_ppf                  -> out/bench_ppf/report/index.html
//   testbed report out/eval1 --dataset data/tabletop --results out/eval1/r.csv
//   testbed report out/study                      (a `testbed optimize` study folder)
//
// Prints where the page went, what was left out, and a JSON summary line.
#include <iostream>

#include "eval/report.h"
#include "eval/report_experiment.h"
#include "eval/report_optimize.h"
#include "tools/cli_common.h"
#include "tools/commands.h"

namespace testbed {

int RunReport(int argc, char** argv) {
  CLI::App app{"HTML report (plots, tables, overlays of detections on ground truth) of a run folder "
               "holding SCORES.json (and bench.json, results.csv, dataset/ when there). Self-contained: "
               "open DIR/report/index.html from disk, offline. A `testbed sweep` folder (sweep.json) gets the sweep page: "
               "score and time vs knob with bootstrap CIs and the breaking point. A `testbed optimize` study folder "
               "(study.json) gets the study page: the objective of every experiment with the running best, its "
               "histogram, and the best sets with their detector statistics. A `testbed experiment` folder "
               "(experiment.json) gets the experiment page: arms x columns over the runs, ratios, the paper's figures.",
               "testbed report"};
  std::string run_dir, out_dir, dataset, results, npm_dir;
  ReportOptions options;
  int threads = 0;
  bool as_json = false;
  app.add_option("dir", run_dir, "run folder (testbed bench --out, or the folder of testbed eval --out)")
      ->required();
  app.add_option("--out", out_dir, "report folder (default DIR/report)");
  app.add_option("--dataset", dataset, "BOP dataset for overlays (default bench.json dataset, else DIR/dataset)");
  app.add_option("--results", results, "BOP results CSV (default DIR/results.csv)");
  app.add_option("--split", options.split, "dataset split of the overlays")->capture_default_str();
  app.add_option("--overlays", options.overlay_images, "number of overlay images (0: none)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  app.add_option("--npm-dir", npm_dir, "node_modules with vega, vega-lite, vega-embed (default env "
                                       "TESTBED_NPM_DIR, else third_party/npm of the checkout)");
  app.add_flag("--json", as_json, "print only the JSON summary");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  options.out_dir = out_dir;
  options.dataset_dir = dataset;
  options.results_file = results;
  options.npm_dir = npm_dir;

  ReportSummary s;
  if (IsExperimentDir(run_dir)) {
    s.index_html = WriteExperimentReport(run_dir, options);
  } else {
    s = IsOptimizeStudyDir(run_dir) ? WriteOptimizeReport(run_dir, options) : WriteReport(run_dir, options);
  }
  nlohmann::json j{{"index_html", s.index_html.string()}, {"plots", s.plots}, {"notes", s.notes}};
  j["overlays"] = nlohmann::json::array();
  for (const auto& p : s.overlays) j["overlays"].push_back(p.string());
  if (!as_json) {
    std::cout << "report: " << s.index_html.string() << " (" << s.plots.size() << " plots, " << s.overlays.size()
              << " overlays)\n";
    for (const std::string& n : s.notes) std::cout << "  note: " << n << "\n";
  }
  std::cout << j.dump() << "\n";
  return 0;
}

}  // namespace testbed
