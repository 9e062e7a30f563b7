// testbed view DIR: a self-contained HTML page to browse a BOP dataset (eval/dataset_view.h).
//
//   testbed view out/data                          -> ./view_data.html
//   testbed view out/bench/dataset --results out/bench/results.csv --out bench_view.html
//
// Prints where the page went and a JSON summary line.
#include <iostream>

#include <nlohmann/json.hpp>

#include "eval/dataset_view.h"
#include "tools/cli_common.h"
#include "tools/commands.h"

namespace testbed {

int RunView(int argc, char** argv) {
  CLI::App app{"Write a self-contained HTML page (offline) to browse a BOP dataset before training on it or "
               "scoring against it: colour images with switchable visible masks, visible boxes, model axes and 3D "
               "boxes, amodal silhouettes; depth with its colour scale in metres; invalid-depth reasons with their "
               "legend and shares; each instance's visib_fract; filters by object and visible fraction. With "
               "--results, the estimates are drawn beside the ground truth.",
               "testbed view"};
  std::string dataset, out, results, npm_dir;
  DatasetViewOptions options;
  bool as_json = false;
  int threads = 0;
  app.add_option("dir", dataset, "BOP dataset folder (testbed generate --out, or a bench's DIR/dataset)")->required();
  app.add_option("--out", out, "HTML file to write (default ./view_NAME.html, NAME the dataset folder's name)");
  app.add_option("--results", results, "BOP results CSV: draw the estimates beside the ground truth");
  app.add_option("--split", options.split, "dataset split")->capture_default_str();
  app.add_option("--scene", options.scene_id, "only this scene (default: every scene)");
  app.add_option("--images", options.max_images, "images shown, spread evenly over the split")
      ->check(CLI::Range(1, 500))
      ->capture_default_str();
  app.add_option("--estimates", options.max_estimates, "estimates drawn per image, highest scores first")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  app.add_option("--npm-dir", npm_dir, "node_modules with vega, vega-lite, vega-embed (default env "
                                       "TESTBED_NPM_DIR, else third_party/npm of the checkout)");
  app.add_flag("--json", as_json, "print only the JSON summary");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;
  const std::filesystem::path dir = std::filesystem::absolute(dataset).lexically_normal();
  options.out_file = out.empty() ? "view_" + (dir.has_filename() ? dir.filename() : dir.parent_path().filename()).string() + ".html"
                                 : out;
  options.results_file = results;
  options.npm_dir = npm_dir;
  const DatasetViewSummary s = WriteDatasetView(dataset, options);
  nlohmann::json j{{"html", s.html.string()},          {"images_total", s.images_total},
                   {"images_shown", s.images_shown},   {"instances_shown", s.instances_shown},
                   {"estimates_shown", s.estimates_shown}, {"obj_ids", s.obj_ids}};
  if (!as_json) {
    std::cout << "view: " << s.html.string() << " (" << s.images_shown << " of " << s.images_total << " images, "
              << s.instances_shown << " instances";
    if (!results.empty()) std::cout << ", " << s.estimates_shown << " estimates";
    std::cout << ")\n";
  }
  std::cout << j.dump() << "\n";
  return 0;
}

}  // namespace testbed
