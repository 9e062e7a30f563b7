#pragma once
// A detector over every image of a BOP dataset split, the library behind `testbed detect`:
// BOP results (the pose CSV; the 2D detections JSON beside it, same name .json, when the
// detector gives boxes) and OUT.detect.json (detector, params, times).
//
//   DetectDatasetOptions o;
//   o.detector = "gt-perturbed"; o.dataset = "data"; o.out = "r.csv";
//   DetectDatasetResult r = DetectDataset(o);
//
// Captures hold rgb, depth, K and world_from_cam only; the gt-perturbed reference (not a
// pipeline) alone reads the dataset's ground truth. 'external' runs a program once over
// the dataset and reads the results it writes.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

namespace testbed {

struct DetectDatasetOptions {
  std::string detector;
  std::filesystem::path dataset;
  std::filesystem::path out;          // pose results CSV
  std::filesystem::path params_file;  // "" = defaults
  std::string split = "test";
  int threads = 0;
};

struct DetectDatasetResult {
  nlohmann::json summary;  // as written to OUT.detect.json
  bool reference = false;
  std::size_t estimates = 0, boxes = 0, images = 0;
  double median_time_per_image_s = 0, train_s = 0, detect_s = 0;
};

// Throws what the reader, the detector's parameters and the detector throw.
DetectDatasetResult DetectDataset(const DetectDatasetOptions& options);

}  // namespace testbed
