#pragma once
// TrainingRenderer: the simulator as a detector's teacher. It renders one model alone
// (no table, no clutter) from view-sphere or turntable viewpoints and returns what a
// sensor would see plus the pose the view was rendered at: training, unlike detection,
// is allowed to know its own training poses.
//
// The model stands at the world origin (world_from_obj = identity); cameras look at the
// centre of its bounding box. Views are a pure function of (model, viewpoints,
// intrinsics). Methods are const and thread-safe (renders are serialised inside).
//
// Caches: a detector may store what it learned under CachePath(name, params, ids), a
// folder keyed by a hash of (detector name, canonical params JSON, model ids and the
// sizes of their meshes), so a change of parameters or models never reuses a stale
// cache.
//
//   TrainingRenderer tr(library, {});
//   for (const TrainingView& v : tr.ViewSphere(3, 100, 0.6)) Learn(v.image, v.cam_from_obj);
//   std::filesystem::path dir = tr.CachePath(Name(), Params().CanonicalJson(), ids);
#include <Eigen/Geometry>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/frame.h"

namespace testbed {

class Renderer;

struct TrainingView {
  int obj_id = 0;
  SensorImage image;   // colour + depth as a sensor sees them
  cv::Mat mask;        // CV_8U 0/255: pixels of the model (the only thing in view)
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();  // metres
};

struct TrainingRenderOptions {
  CameraIntrinsics intrinsics;  // default 640 x 480, f = 525
  Eigen::Vector3f background{0.35f, 0.37f, 0.40f};  // sRGB
  double ambient = 0.4;
  // Root of detector caches; empty: $TESTBED_CACHE, else the system temp dir /testbed_cache.
  std::filesystem::path cache_root;
  int threads = 0;  // render threads, 0 = all cores
};

class TrainingRenderer {
 public:
  explicit TrainingRenderer(const ModelLibrary& library, TrainingRenderOptions options = {});
  ~TrainingRenderer();
  TrainingRenderer(const TrainingRenderer&) = delete;
  TrainingRenderer& operator=(const TrainingRenderer&) = delete;

  const ModelLibrary& Library() const { return library_; }
  const TrainingRenderOptions& Options() const { return options_; }

  // One view of model `obj_id` from camera `world_from_cam`. Throws on an unknown id.
  TrainingView Render(int obj_id, const Eigen::Isometry3d& world_from_cam) const;
  // n views on a Fibonacci sphere (upper half if `hemisphere`) of `radius` metres
  // around the bounding-box centre (scenes/generators.h SampleViewSphere).
  std::vector<TrainingView> ViewSphere(int obj_id, int n, double radius,
                                       bool hemisphere = true) const;
  // n views at equal azimuth steps, `elevation_deg` above the horizon, `distance` metres.
  std::vector<TrainingView> Turntable(int obj_id, int n, double elevation_deg,
                                      double distance) const;

  // 16 hex digits: hash of (detector name, params JSON, ids, each mesh's vertex and
  // triangle counts). Order of `model_ids` does not matter.
  std::string CacheKey(const std::string& detector_name, const std::string& params_json,
                       std::vector<int> model_ids) const;
  // cache_root / detector_name / CacheKey(...); created if missing.
  std::filesystem::path CachePath(const std::string& detector_name, const std::string& params_json,
                                  const std::vector<int>& model_ids) const;
  std::filesystem::path CacheRoot() const;

 private:
  const ModelLibrary& library_;
  TrainingRenderOptions options_;
  std::unique_ptr<Renderer> renderer_;
  mutable std::mutex mutex_;
};

}  // namespace testbed
