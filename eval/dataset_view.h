#pragma once
// `testbed view DIR`: one self-contained HTML page to look at a BOP dataset before
// training on it or scoring against it (the report's Vega libraries inlined, offline).
//
//   DatasetViewOptions o;
//   o.out_file = "view.html";
//   o.results_file = "run/results.csv";      // optional: estimates beside ground truth
//   DatasetViewSummary s = WriteDatasetView("data/tabletop", o);
//
// Per shown image: the colour image with switchable layers (visible masks, visible-box
// rectangles, model axes and 3D boxes, amodal silhouettes), the depth map with its colour
// scale in metres, the invalid-depth reasons with their colour legend and counts, the
// instances' visib_fract table; with a results file, a second copy of the image with the
// estimates' 3D boxes and axes. Filters by object and minimum visible fraction hide
// instances (and images left without any) in the page.
#include <filesystem>
#include <string>
#include <vector>

namespace testbed {

struct DatasetViewOptions {
  std::filesystem::path out_file;      // required: the HTML file (written atomically)
  std::filesystem::path results_file;  // empty: no estimates
  std::filesystem::path npm_dir;       // as ReportOptions::npm_dir
  std::string split = "test";
  int scene_id = -1;    // -1: every scene of the split
  int max_images = 24;  // spread evenly over the split's images, 1 .. 500
  int max_estimates = 20;  // per image, highest scores first
  // Returns false and names the field, its value and the constraint.
  bool IsValid(std::string* error) const;
};

struct DatasetViewSummary {
  std::filesystem::path html;
  int images_total = 0;  // images of the split (or scene)
  int images_shown = 0;
  int instances_shown = 0;
  int estimates_shown = 0;
  std::vector<int> obj_ids;  // objects of the shown images, ascending
};

// Throws std::invalid_argument on bad options, std::runtime_error naming the file on a
// bad or missing dataset / results file; nothing is left at out_file on failure.
DatasetViewSummary WriteDatasetView(const std::filesystem::path& dataset_dir, const DatasetViewOptions& options);

}  // namespace testbed
