#include "detectors/fast3d/fast3d_detector.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <mutex>
#include <stdexcept>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "detectors/fast3d/depth_scale.h"
#include "detectors/fast3d/features.h"
#include "detectors/fast3d/place_matching.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed {

using fast3d::PlaceFeatures;

const std::vector<ParamSpec>& Fast3dParamSpecs() {
  static const std::vector<ParamSpec> specs = {
      ParamSpec::String("features", "fast3d", "salient points + descriptors: fast3d (III-B, III-C) | sift (Table I's baseline)"),
      ParamSpec::Int("fast_threshold_train", 60, "FAST intensity threshold on reference views (paper: 60)", 1, 255),
      ParamSpec::Int("fast_threshold_test", 50, "FAST intensity threshold on queries (paper: 50)", 1, 255),
      ParamSpec::Number("omega0_px", 25, "reference neighbourhood side, pixels, at depth0_mm (paper: 25)", 3, 201),
      ParamSpec::Number("depth0_mm", 1700, "depth of the reference neighbourhood (paper: 1700 mm)", 100, 10000),
      ParamSpec::Number("rho_mm", 200, "depth difference along the diagonals (paper: 200 mm)", 1, 10000),
      ParamSpec::Number("tau", 0.2, "fraction of diagonal pixels outside rho that discards a point (paper: not given)", 0.001, 1),
      ParamSpec::Number("depth_scale_a", 0.001716, "scale-depth line y = a x + b: a (paper: 0.001716)", 1e-6, 1),
      ParamSpec::Number("depth_scale_b", 0.2735, "scale-depth line: b, mm per pixel (paper: 0.2735)", -100, 100),
      ParamSpec::Bool("calibrate_depth_scale", true,
                      "fit a, b in Train by imaging a 30 cm plate at 0.8-3 m through train_sensor (III-A); false: use a, b"),
      ParamSpec::Int("patch_px", 25, "rectified patch side, pixels (paper: 25)", 8, 128),
      ParamSpec::Number("plane_inlier_mm", 5, "RANSAC plane threshold of a neighbourhood, mm", 0.1, 100),
      ParamSpec::Int("sift_features", 0, "sift: keypoints kept (0 = all)", 0, 100000),
      ParamSpec::Int("flann_trees", 4, "randomised k-d trees", 1, 64),
      ParamSpec::Int("flann_checks", 32, "leaves checked per query (best-bin-first)", 1, 100000),
      ParamSpec::Number("ratio", 0.8, "nearest / second-nearest descriptor distance", 0.05, 1),
      ParamSpec::Int("ransac_iterations", 500, "RANSAC samples", 1, 1000000),
      ParamSpec::Number("ransac_inlier_mm", 30, "RANSAC: 3D distance of an inlier pair, mm", 0.1, 1000),
      ParamSpec::Int("min_inliers", 4, "consistent pairs for a match (paper: at least 4)", 3, 100000),
      ParamSpec::String("places_preset", "corridor_places", "places preset whose corridor is learned (generator places)"),
      ParamSpec::String("places_poster_texture", "",
                        "poster print of the learned corridor: shapes | dead_leaves (empty = the preset's; match a "
                        "scene patch of places.poster_texture)"),
      ParamSpec::String("train_sensor", "kinect_v1", "sensor of the reference views and the depth-scale calibration"),
      ParamSpec::Number("reference_distance_m", 1.0, "reference view: frontal, this far from each poster (paper: 1 m)", 0.3, 5),
      ParamSpec::Int("seed", 1, "random seed (RANSAC, reference-view noise)", 0, 1e15),
  };
  return specs;
}

struct Fast3dDetector::Impl {
  std::string features;
  fast3d::Fast3dOptions fast;
  int fast_threshold_train = 60, fast_threshold_test = 50, sift_features = 0;
  fast3d::MatchOptions match;
  std::uint64_t seed = 1;
  std::vector<fast3d::PlaceModel> places;
  fast3d::DepthScaleFit depth_fit;
  bool calibrated = false;
  double time_train_s = 0;
  mutable std::mutex mutex;
  mutable std::vector<Fast3dQueryStats> queries;

  PlaceFeatures Extract(const SensorImage& image, bool training) const {
    if (features == "sift") return fast3d::ExtractSift(image, sift_features);
    fast3d::Fast3dOptions o = fast;
    o.fast_threshold = training ? fast_threshold_train : fast_threshold_test;
    return fast3d::ExtractFast3d(image, o);
  }
};

Fast3dDetector::Fast3dDetector(DetectorParams params) : params_(std::move(params)), impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.features = params_.String("features");
  if (m.features != "fast3d" && m.features != "sift")
    throw std::invalid_argument("detector 'fast3d': parameter 'features': must be fast3d or sift (got " + m.features + ")");
  m.fast_threshold_train = static_cast<int>(params_.Int("fast_threshold_train"));
  m.fast_threshold_test = static_cast<int>(params_.Int("fast_threshold_test"));
  m.fast.omega0_px = params_.Number("omega0_px");
  m.fast.depth0_mm = params_.Number("depth0_mm");
  m.fast.rho_mm = params_.Number("rho_mm");
  m.fast.tau = params_.Number("tau");
  m.fast.depth_scale.a = params_.Number("depth_scale_a");
  m.fast.depth_scale.b = params_.Number("depth_scale_b");
  if (m.fast.depth_scale.MmPerPixel(100) <= 0)
    throw std::invalid_argument("detector 'fast3d': parameter 'depth_scale_b': a * 100 mm + b must be > 0");
  m.fast.patch_px = static_cast<int>(params_.Int("patch_px"));
  m.fast.plane_inlier_m = 1e-3 * params_.Number("plane_inlier_mm");
  m.sift_features = static_cast<int>(params_.Int("sift_features"));
  m.match.trees = static_cast<int>(params_.Int("flann_trees"));
  m.match.checks = static_cast<int>(params_.Int("flann_checks"));
  m.match.ratio = params_.Number("ratio");
  m.match.ransac.iterations = static_cast<int>(params_.Int("ransac_iterations"));
  m.match.ransac.inlier_m = 1e-3 * params_.Number("ransac_inlier_mm");
  m.match.ransac.min_inliers = static_cast<int>(params_.Int("min_inliers"));
  m.seed = static_cast<std::uint64_t>(params_.Int("seed"));
  if (const std::string t = params_.String("places_poster_texture"); !t.empty() && t != "shapes" && t != "dead_leaves")
    throw std::invalid_argument("detector 'fast3d': parameter 'places_poster_texture': must be empty, \"shapes\" or "
                                "\"dead_leaves\" (got \"" + t + "\")");
  try {
    (void)LoadSensorPreset(params_.String("train_sensor"));  // fails now, not in Train
  } catch (const std::exception& e) {
    throw std::invalid_argument("detector 'fast3d': parameter 'train_sensor': " + std::string(e.what()));
  }
}

Fast3dDetector::~Fast3dDetector() = default;

std::string Fast3dDetector::Description() const {
  return "paper 001 FAST+3D place localisation: FAST + depth-uniformity check, plane-rectified SIFT histograms, "
         "FLANN, RANSAC + Horn";
}

namespace {

// The reference views of every place of `preset`'s corridor: (place, image) pairs.
std::vector<std::pair<int, SensorImage>> RenderReferenceViews(const ScenePreset& preset, const SensorPreset& sensor,
                                                              double distance_m, std::uint64_t seed) {
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(preset, &lib);
  Scene scene = GenerateScene(preset, lib, SceneSeed(seed, 0));
  const CorridorGeometry g = CorridorLayout(preset.places);
  scene.cameras.clear();
  for (std::size_t k = 0; k < g.places.size(); ++k) {
    const PlaceGeometry& pl = g.places[k];
    const Eigen::Isometry3d world_from_cam = LookAt(pl.poster_centre + distance_m * pl.normal, pl.poster_centre);
    CameraSpec cam = RigCameras(preset.camera, static_cast<int>(k), world_from_cam).at(0);
    cam.name = "place" + std::to_string(k);
    scene.cameras.push_back(cam);
  }
  Renderer renderer(lib);
  renderer.SetScene(scene);
  const SensorSimulator sim(renderer, sensor);
  RenderOptions ro;
  ro.ground_truth = false;
  std::vector<std::pair<int, SensorImage>> out;
  for (std::size_t k = 0; k < scene.cameras.size(); ++k)
    out.emplace_back(static_cast<int>(k), sim.Capture(scene.cameras[k], ro, seed, static_cast<int>(k)).frame.image);
  return out;
}

}  // namespace

void Fast3dDetector::Train(const ModelLibrary&, const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  ScenePreset preset = FindPreset(params_.String("places_preset"));
  if (!params_.String("places_poster_texture").empty()) preset.places.poster_texture = params_.String("places_poster_texture");
  if (preset.generator != "places")
    throw std::invalid_argument("detector 'fast3d': parameter 'places_preset': must name a preset of generator places (got " +
                                params_.String("places_preset") + ")");
  const SensorPreset sensor = LoadSensorPreset(params_.String("train_sensor"));
  if (params_.Bool("calibrate_depth_scale")) {
    m.depth_fit = fast3d::CalibrateDepthScale(sensor, renderer.Options().intrinsics);
    m.fast.depth_scale = m.depth_fit.function;
    m.calibrated = true;
  }
  m.places.clear();
  for (auto& [place, image] : RenderReferenceViews(preset, sensor, params_.Number("reference_distance_m"), m.seed)) {
    m.places.push_back(fast3d::BuildPlaceModel(place, m.Extract(image, true), image.world_from_cam.inverse(), m.match));
  }
  m.time_train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Detections Fast3dDetector::Detect(const Capture& capture) const {
  const auto t0 = std::chrono::steady_clock::now();
  const Impl& m = *impl_;
  const SensorImage& image = capture.Image(0);
  Fast3dQueryStats st;
  st.scene_id = capture.SceneId();
  st.im_id = capture.ImId();
  const PlaceFeatures q = m.Extract(image, false);
  const auto t1 = std::chrono::steady_clock::now();
  st.fast_points = q.fast_points;
  st.salient_points = q.salient_points;
  st.descriptors = q.descriptors.rows;
  fast3d::PlaceMatch best;
  for (const fast3d::PlaceModel& place : m.places) {
    const std::uint64_t seed = HashKey({m.seed, static_cast<std::uint64_t>(capture.SceneId()),
                                        static_cast<std::uint64_t>(capture.ImId()), static_cast<std::uint64_t>(place.place)});
    fast3d::PlaceMatch r = fast3d::MatchPlace(place, q, m.match, seed);
    if (r.found && (!best.found || r.inliers > best.inliers)) best = std::move(r);
    if (!best.found && r.correspondences > st.correspondences) st.correspondences = r.correspondences;
  }
  Detections out;
  if (best.found) {
    const fast3d::PlaceModel& ref = m.places[static_cast<std::size_t>(best.place)];
    Detection d;
    d.obj_id = kFirstPosterPropId + best.place;
    d.score = best.inliers;
    d.cam_from_obj = best.ref_from_query.inverse() * ref.cam_from_world;
    const cv::Rect box = cv::boundingRect(best.inlier_pixels);
    d.box = std::array<double, 4>{double(box.x), double(box.y), double(std::max(1, box.width)), double(std::max(1, box.height))};
    d.sensor = image.camera;
    out.detections.push_back(d);
    st.place = best.place;
    st.correspondences = best.correspondences;
    st.inliers = best.inliers;
  }
  const auto t2 = std::chrono::steady_clock::now();
  st.time_features_s = std::chrono::duration<double>(t1 - t0).count();
  st.time_match_s = std::chrono::duration<double>(t2 - t1).count();
  st.time_total_s = std::chrono::duration<double>(t2 - t0).count();
  std::lock_guard<std::mutex> lock(m.mutex);
  m.queries.push_back(st);
  return out;
}

std::vector<Fast3dQueryStats> Fast3dDetector::QueryStats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<Fast3dQueryStats> q = impl_->queries;
  std::sort(q.begin(), q.end(), [](const auto& a, const auto& b) {
    return std::make_pair(a.scene_id, a.im_id) < std::make_pair(b.scene_id, b.im_id);
  });
  return q;
}

std::string Fast3dDetector::StatisticsJson() const {
  const Impl& m = *impl_;
  nlohmann::json tr;
  tr["places"] = m.places.size();
  double ref = 0;
  for (const auto& p : m.places) ref += p.features.descriptors.rows;
  tr["mean_reference_descriptors"] = m.places.empty() ? 0.0 : ref / m.places.size();
  tr["depth_scale_a"] = m.fast.depth_scale.a;
  tr["depth_scale_b"] = m.fast.depth_scale.b;
  if (m.calibrated) tr["depth_scale_rms_mm_per_px"] = m.depth_fit.rms_mm_per_pixel;
  tr["time_train_s"] = m.time_train_s;
  const std::vector<Fast3dQueryStats> qs = QueryStats();
  nlohmann::json q;
  q["captures"] = qs.size();
  if (!qs.empty()) {
    double f = 0, s = 0, d = 0, c = 0, in = 0, loc = 0, tf = 0, tm = 0, tt = 0;
    for (const auto& x : qs) {
      f += x.fast_points;
      s += x.salient_points;
      d += x.descriptors;
      c += x.correspondences;
      in += x.inliers;
      loc += x.place >= 0;
      tf += x.time_features_s;
      tm += x.time_match_s;
      tt += x.time_total_s;
    }
    const double n = static_cast<double>(qs.size());
    q["mean_detected_points"] = f / n;
    q["mean_salient_points"] = s / n;
    q["mean_descriptors"] = d / n;
    q["mean_correspondences"] = c / n;
    q["mean_inliers"] = in / n;
    q["matched_fraction"] = loc / n;
    q["mean_time_features_s"] = tf / n;
    q["mean_time_match_s"] = tm / n;
    q["mean_time_total_s"] = tt / n;
    // Table II's per-place points: means over the queries matched to each place (the
    // detector does not know the true place; eval's breakdowns.places has the per-GT-place
    // rates, times and inliers).
    std::map<int, std::array<double, 4>> by;  // matched, descriptors, inliers, time
    for (const auto& x : qs) {
      if (x.place < 0) continue;
      auto& b = by[x.place];
      b[0] += 1;
      b[1] += x.descriptors;
      b[2] += x.inliers;
      b[3] += x.time_total_s;
    }
    nlohmann::json bp = nlohmann::json::object();
    for (const auto& [place, b] : by) {
      bp[std::to_string(kFirstPosterPropId + place)] = {{"matched_queries", b[0]},
                                                         {"mean_descriptors", b[1] / b[0]},
                                                         {"mean_inliers", b[2] / b[0]},
                                                         {"mean_time_total_s", b[3] / b[0]}};
    }
    q["by_estimated_place"] = bp;
  }
  nlohmann::json j;
  j["training"] = tr;
  j["query"] = q;
  return j.dump();
}

}  // namespace testbed
