#pragma once
// Pieces shared by `testbed detect` and `testbed bench`: detector construction (with the
// ground-truth oracle only for the reference detector), conversion of Detections to BOP
// results, params files, a model library from a BOP dataset's models/.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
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

// Per-image detection times of an external program, the one definition `detect` and
// `bench` share (and eval's time column): the results' time column where the program gave
// one (BOP: the same for every row of an image), else the program's wall time spread
// evenly over every image of the split's complete scenes.
struct ExternalImageTimes {
  std::vector<std::pair<int, int>> images;  // (scene_id, im_id), sorted
  std::vector<double> seconds;              // per entry of `images`
  bool from_results = false;                // the time column, not wall / images
};
inline ExternalImageTimes ExternalTimes(const std::vector<PoseEstimate>& estimates,
                                        const BopReader& reader, const std::string& split,
                                        double wall_s) {
  ExternalImageTimes t;
  std::map<std::pair<int, int>, double> time_of;
  for (const PoseEstimate& e : estimates)
    if (e.time_s >= 0) time_of.emplace(std::make_pair(e.scene_id, e.im_id), e.time_s);
  t.from_results = !time_of.empty();
  if (t.from_results) {
    for (const auto& [key, s] : time_of) {
      t.images.push_back(key);
      t.seconds.push_back(s);
    }
    return t;
  }
  for (int scene : reader.Scenes(split))
    for (const auto& [im, image] : reader.LoadScene(split, scene).images) t.images.emplace_back(scene, im);
  t.seconds.assign(t.images.size(), wall_s / static_cast<double>(std::max<std::size_t>(1, t.images.size())));
  return t;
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
