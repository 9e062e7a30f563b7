// testbed detect --detector D --dataset DIR --out R.csv: run a detector over every image
// of a BOP split and write BOP results (R.csv; R.json with 2D boxes when the detector
// gives boxes; R.detect.json with the run's summary).
// Flags, DetectDataset (tools/loop/detect_dataset.h), one summary line.
#include <cstdio>

#include "detectors/detector.h"
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/loop/detect_dataset.h"

namespace testbed {

int RunDetect(int argc, char** argv) {
  std::string detectors_list;
  for (const DetectorInfo& d : RegisteredDetectors())
    detectors_list += "\n  " + d.name + ": " + d.description + "\n" + DescribeParams(d.params);
  CLI::App app{"Run a detector over every image of a BOP dataset split and write BOP results: "
               "the pose CSV (--out; BOP names it METHOD_DATASET-SPLIT.csv), the 2D detections "
               "JSON beside it (same name, .json) when the detector gives boxes, and "
               "OUT.detect.json (detector, params, times). Captures hold rgb, depth, K and "
               "world_from_cam only; the gt-perturbed reference (not a pipeline) alone reads "
               "the dataset's ground truth. 'external' runs a program once over the dataset "
               "and reads the results it writes.\n\nDetectors and their --params keys:" +
                   detectors_list,
               "testbed detect"};
  std::string detector_name, dataset_dir, out_csv, params_file, split = "test";
  int threads = 0;
  app.add_option("--detector", detector_name, "detector name (see above)")->required();
  app.add_option("--dataset", dataset_dir, "BOP dataset folder")->required();
  app.add_option("--out", out_csv, "pose results CSV to write")->required();
  app.add_option("--params", params_file, "JSON file with the detector's parameters");
  app.add_option("--split", split, "split folder to run on");
  AddThreadsFlag(app, threads);
  if (int rc = ParseFlags(app, argc, argv); rc >= 0) return rc;

  DetectDatasetOptions o;
  o.detector = detector_name;
  o.dataset = dataset_dir;
  o.out = out_csv;
  o.params_file = params_file;
  o.split = split;
  o.threads = threads;
  const DetectDatasetResult r = DetectDataset(o);
  std::printf("%s: %zu estimates%s over %zu images of %s/%s by %s%s; median %.4f s per image, "
              "train %.2f s, detect %.2f s\n",
              o.out.c_str(), r.estimates, r.boxes == 0 ? "" : (", " + std::to_string(r.boxes) + " 2D boxes").c_str(),
              r.images, dataset_dir.c_str(), split.c_str(), detector_name.c_str(),
              r.reference ? " (reference, not a pipeline)" : "", r.median_time_per_image_s, r.train_s, r.detect_s);
  return 0;
}

}  // namespace testbed
