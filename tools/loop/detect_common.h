#pragma once
// Pieces shared by `testbed detect` and `testbed bench`: detector construction (with the
// ground-truth oracle only for the reference detector), conversion of Detections to BOP
// results, params files, a model library from a BOP dataset's models/.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "detectors/detector.h"
#include "eval/results_io.h"
#include "models/model_io.h"
#include "models/model_library.h"
#include "sim/bop_dataset.h"

namespace testbed {

// Contents of --params (empty path: "{}"). Throws naming the file.
inline std::string ReadParamsFile(const std::filesystem::path& path) {
  if (path.empty()) return "{}";
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open params file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// BOP results rows of one capture: every detection with a pose (camera 0 of the
// capture); time = the capture's detection time (BOP: same for every row of an image).
inline void AppendPoseEstimates(const Capture& capture, const Detections& dets, double time_s,
                                std::vector<PoseEstimate>& out) {
  for (const Detection& d : dets.detections) {
    if (!d.cam_from_obj) continue;
    if (!d.sensor.empty() && d.sensor != capture.Image(0).camera) continue;
    PoseEstimate e;
    e.scene_id = capture.SceneId();
    e.im_id = capture.ImId();
    e.obj_id = d.obj_id;
    e.score = d.score;
    e.cam_from_obj = *d.cam_from_obj;
    e.time_s = time_s;
    out.push_back(e);
  }
}

// 2D rows (BOP 2022 detections): every detection with a box.
inline void AppendDetections2d(const Capture& capture, const Detections& dets, double time_s,
                               std::vector<Detection2d>& out) {
  for (const Detection& d : dets.detections) {
    if (!d.box) continue;
    Detection2d b;
    b.scene_id = capture.SceneId();
    b.image_id = capture.ImId();
    b.category_id = d.obj_id;
    b.score = d.score;
    b.bbox = *d.box;
    if (!d.mask.empty()) {
      b.has_segmentation = true;
      b.segmentation = EncodeRle(d.mask);
    }
    b.time_s = time_s;
    out.push_back(b);
  }
}

// The BOP 2D detections file beside a pose results file: R.csv -> R.json.
inline std::filesystem::path Detections2dPathFor(const std::filesystem::path& results_csv) {
  std::filesystem::path p = results_csv;
  return p.replace_extension(".json");
}

// Models of a BOP dataset (models/obj_*.ply in mm, models_info.json) as a library.
inline ModelLibrary LibraryFromBop(const BopReader& reader) {
  ModelLibrary lib;
  for (const auto& [id, info] : reader.ModelsInfo()) {
    Model m;
    m.id = id;
    m.name = "obj_" + std::to_string(id);
    m.category = "bop";
    m.source = reader.ModelPath(id).string();
    m.mesh = LoadMesh(reader.ModelPath(id), 0.001);
    m.info = info;
    lib.Add(std::move(m));
  }
  return lib;
}

}  // namespace testbed
