#pragma once
// HTML reports of a run folder (`testbed bench` / `testbed eval` output): one
// self-contained RUN/report/index.html that works offline opened from disk.
//
// Inputs (all optional but SCORES.json; what is missing is left out and said so):
//   RUN/SCORES.json   headline numbers, curves (pr_curve, fppi_curve), breakdowns by
//                     object / visibility / clutter / distance
//   RUN/bench.json    run info table, per-image times (time_per_image_s list), dataset
//   RUN/results.csv   per-image times when bench.json has none; estimates for overlays
//   RUN/dataset/      (or bench.json "dataset") BOP dataset for the overlays
//
// Page: headline numbers, a note when the detector is the `gt-perturbed` reference, run
// info, Vega-Lite plots (PR curve, FPPI curve, recall vs visibility / clutter / distance,
// recall per object, time per image as histogram and over images), the per-object table,
// and image overlays: GT model contours in green and estimated ones in orange-red over
// the RGB (each model rendered alone at its cam_from_obj by the sim ray caster, contours
// of its mask), written to report/overlays/*.png and embedded as base64.
//
// A sweep folder (`testbed sweep --out`: RUN/sweep.json, no RUN/SCORES.json) gets the
// sweep page instead: the breaking point(s), the break score vs the break knob with the
// per-scene bootstrap CI band (recall), its level and the breaking point marked, every
// rate score vs the knob, time per image vs the knob, measured vs requested knob values,
// and the table of grid points.
//
// Vega (5), Vega-Lite (5) and vega-embed (6) are inlined from the npm install of
// tools/install_deps.sh: third_party/npm/node_modules of this checkout, or env
// TESTBED_NPM_DIR (a node_modules folder, or the folder holding one).
//
//   ReportSummary s = WriteReport("out/bench_ppf");
//   std::cout << s.index_html << "\n";
#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "eval/pose_error.h"
#include "eval/results_io.h"

namespace testbed {

struct ReportOptions {
  std::filesystem::path out_dir;       // empty: RUN/report
  std::filesystem::path dataset_dir;   // empty: bench.json "dataset", else RUN/dataset
  std::filesystem::path results_file;  // empty: RUN/results.csv
  std::filesystem::path npm_dir;       // empty: env TESTBED_NPM_DIR, else the checkout's
  std::string split = "test";
  int overlay_images = 6;    // 0: no overlays
  int max_estimates_drawn = 20;  // per overlay image, highest scores first
  // Returns false and names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

struct ReportSummary {
  std::filesystem::path index_html;
  std::vector<std::string> plots;  // chart ids in page order (one Vega-Lite spec each)
  std::vector<std::filesystem::path> overlays;  // PNG files written
  std::vector<std::string> notes;  // what was left out and why
};

// The three scripts the page inlines.
struct VegaScripts {
  std::filesystem::path vega, vega_lite, vega_embed;
};
// Throws std::runtime_error naming the missing file and how to install it.
VegaScripts FindVegaScripts(const std::filesystem::path& npm_dir = {});

// Writes the report. Throws std::runtime_error naming the file (and field) on a missing
// or malformed SCORES.json / bench.json / results, or missing scripts;
// std::invalid_argument on bad options. Overlay problems (no dataset, unknown model)
// become notes.
ReportSummary WriteReport(const std::filesystem::path& run_dir, const ReportOptions& options = {});

// One model to outline: its id and pose (metres) in the camera.
struct OverlayPose {
  int obj_id = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  std::string label;  // drawn beside the contour; empty: none
};

// `bgr` (CV_8UC3) with the outlines of `gts` (green) and `estimates` (orange-red), each
// model rendered alone at its pose with intrinsics K. `library` must hold every obj_id.
cv::Mat DrawPoseOverlay(const cv::Mat& bgr, const Eigen::Matrix3d& K, const std::vector<OverlayPose>& gts,
                        const std::vector<OverlayPose>& estimates, ObjectDepthRenderer& renderer);

}  // namespace testbed
