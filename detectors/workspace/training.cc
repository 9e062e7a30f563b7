// Paper 004, section 5.1: the classifier learns from segments the pipeline itself
// produced. Each target item is placed, rotated and moved on the table before the four
// rig cameras; each camera's view of the item (TrainingRenderer: the item alone, its mask
// standing in for the foreground mask of background subtraction) becomes foreground
// points in the world; the merged points go through the voxel grid, ground projection,
// contours and back-projection; the largest segment is described (ESF) and labelled.
//
// Which sensor: the run's (RunSensorAware; parameter train_sensor). With the ideal sensor
// the item is rendered alone (TrainingRenderer, ideal depth: the forest and its caches as
// before). With any other sensor the depth the pipeline sees depends on what surrounds
// the item (a stereo matcher matches the item against the table behind it, smears its
// edges into the table, loses thin parts), so each placement puts the item on the table
// of train_preset's empty hall (EmptyScene: no other item, no person; the preset's rig
// cameras of time step 0, lights and table) and captures the four cameras through the
// sensor (faithful stereo for zed_2k); the item's visible ground-truth mask stands in for
// the foreground mask, the measured depth gives its points. The forest then learns the
// segments the run's cameras produce (paper 5.1: its own pipeline, its own cameras).
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "core/parallel.h"
#include "core/random.h"
#include "detectors/background.h"
#include "detectors/training_renderer.h"
#include "detectors/workspace/detector_impl.h"
#include "scenes/generators.h"
#include "scenes/preset.h"
#include "scenes/props.h"
#include "scenes/scene.h"
#include "sim/renderer.h"
#include "sim/sensor.h"

namespace testbed {

using namespace sharework;

std::vector<Eigen::Isometry3d> ShareworkTrainingRig(const ShareworkDetector::Impl& m) {
  std::vector<Eigen::Isometry3d> rig;
  const double sx[4] = {1, -1, -1, 1}, sy[4] = {1, 1, -1, -1};
  for (int k = 0; k < 4; ++k) {
    rig.push_back(LookAt(Eigen::Vector3d(sx[k] * 0.5 * m.floor_x_m, sy[k] * 0.5 * m.floor_y_m, m.mount_height_m),
                         Eigen::Vector3d::Zero()));
  }
  return rig;
}

namespace {

struct TrainingSample {
  std::vector<std::vector<float>> descriptors;
  int obj_id = 0;
};

// A placement's training sample: the rig's foreground frames segmented, the largest
// segment described (none: no descriptors).
TrainingSample SampleOfLargestSegment(const ShareworkDetector::Impl& m, int obj_id,
                                      const std::vector<ForegroundFrame>& frames, std::uint64_t describe_seed) {
  std::vector<const ForegroundFrame*> set;
  for (const auto& f : frames) set.push_back(&f);
  const std::vector<Segment> segments = SegmentFrames(set, m.seg);
  TrainingSample out;
  out.obj_id = obj_id;
  const Segment* best = nullptr;
  for (const Segment& s : segments)
    if (!best || s.points > best->points) best = &s;
  if (best) out.descriptors = DescribeSegment(*best, set, m.strategy, m.leaf_m, describe_seed);
  return out;
}

// One placement: the item at a random position and yaw on the table, seen by the rig.
TrainingSample Placement(const ShareworkDetector::Impl& m, const TrainingRenderer& renderer,
                         const std::vector<Eigen::Isometry3d>& rig, int obj_id, int p) {
  RandomStream rng(HashKey({m.seed, 0x7EA1ull, static_cast<std::uint64_t>(obj_id), static_cast<std::uint64_t>(p)}));
  Eigen::Isometry3d world_from_obj = Eigen::Isometry3d::Identity();
  world_from_obj.linear() = Eigen::AngleAxisd(rng.Uniform(0, 2 * M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  world_from_obj.translation() =
      Eigen::Vector3d(rng.Uniform(-0.5, 0.5) * m.area_x_m, rng.Uniform(-0.5, 0.5) * m.area_y_m, 0);
  std::vector<ForegroundFrame> frames;
  for (std::size_t c = 0; c < rig.size(); ++c) {
    const TrainingView v = renderer.Render(obj_id, world_from_obj.inverse() * rig[c]);
    frames.push_back(ForegroundPoints(v.mask, v.image.depth, v.image.intrinsics, rig[c], m.seg));
    frames.back().rig_camera = static_cast<int>(c);
  }
  return SampleOfLargestSegment(m, obj_id, frames, HashKey({m.seed, 0xDE5Cull, rng.Next()}));
}

// The sensor path's set-up: the empty hall of train_preset with its rig cameras (time
// step 0) at the run's intrinsics, the models it needs, and the sensor.
struct TrainingHall {
  ModelLibrary library;
  Scene empty;                    // EmptyScene of the preset's first scene
  std::vector<CameraSpec> cameras;  // rig cameras of time step 0
  SensorPreset sensor;
};

std::unique_ptr<TrainingHall> MakeTrainingHall(const ShareworkDetector::Impl& m, const ModelLibrary& items,
                                               const TrainingRenderer& renderer, const SensorPreset& sensor) {
  auto hall = std::make_unique<TrainingHall>();
  const ScenePreset preset = FindPreset(m.train_preset);
  hall->library = ModelLibrary::Builtin();
  for (int id : items.Ids())
    if (!hall->library.Contains(id)) hall->library.Add(*items.Get(id));
  AddPropModels(preset, &hall->library);
  hall->empty = EmptyScene(GenerateScene(preset, hall->library, SceneSeed(m.seed, 0)));
  for (const CameraSpec& c : hall->empty.cameras)
    if (c.frame == 0) {
      CameraSpec cam = c;
      cam.intrinsics = renderer.Options().intrinsics;  // the run's (the sensor may override them again)
      hall->cameras.push_back(cam);
    }
  hall->empty.cameras = hall->cameras;
  if (hall->cameras.empty())
    throw std::invalid_argument("detector 'sharework': parameter 'train_preset': preset " + m.train_preset +
                                " has no camera at time step 0");
  hall->sensor = sensor;
  return hall;
}

// One placement on the hall's table through the sensor: the item at a random position and
// yaw (the same draw as Placement), each rig camera's capture, the item's visible mask as
// the foreground, the measured depth as its points.
TrainingSample HallPlacement(const ShareworkDetector::Impl& m, const TrainingHall& hall, Renderer& renderer, int obj_id,
                             int p) {
  RandomStream rng(HashKey({m.seed, 0x7EA1ull, static_cast<std::uint64_t>(obj_id), static_cast<std::uint64_t>(p)}));
  const double yaw = rng.Uniform(0, 2 * M_PI);
  const double x = rng.Uniform(-0.5, 0.5) * m.area_x_m, y = rng.Uniform(-0.5, 0.5) * m.area_y_m;
  const ModelInfo& info = hall.library.Get(obj_id)->info;
  ObjectInstance inst;
  inst.obj_id = obj_id;
  inst.world_from_obj.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  inst.world_from_obj.translation() = Eigen::Vector3d(x, y, -info.min.z());  // resting on the table top
  Scene scene = hall.empty;
  scene.instances.push_back(inst);
  const std::size_t item = scene.instances.size() - 1;
  renderer.SetScene(scene);
  const SensorSimulator sim(renderer, hall.sensor);
  RenderOptions ro;
  ro.threads = 1;
  const std::uint64_t seed =
      HashKey({m.seed, 0x5E45ull, static_cast<std::uint64_t>(obj_id), static_cast<std::uint64_t>(p)});
  std::vector<ForegroundFrame> frames;
  for (std::size_t c = 0; c < hall.cameras.size(); ++c) {
    SensorFrame sf = sim.Capture(hall.cameras[c], ro, seed, static_cast<int>(c));
    const SensorImage& img = sf.frame.image;
    frames.push_back(ForegroundPoints(sf.frame.gt.instances.at(item).mask_visib, img.depth, img.intrinsics,
                                      img.world_from_cam, m.seg));
    frames.back().rig_camera = static_cast<int>(c);
  }
  return SampleOfLargestSegment(m, obj_id, frames, HashKey({m.seed, 0xDE5Cull, rng.Next()}));
}

// The sensor the training placements go through (train_sensor; "run": the run's, ideal
// when the loop did not tell one).
SensorPreset TrainingSensor(const ShareworkDetector::Impl& m) {
  if (m.train_sensor != "run") return LoadSensorPreset(m.train_sensor);
  return m.run_sensor ? *m.run_sensor : LoadSensorPreset("ideal");
}

// The sensor preset's identity for the cache key: its name and the text of its file.
nlohmann::json SensorKey(const SensorPreset& s) {
  std::string text;
  if (!s.source.empty()) {
    std::ifstream in(s.source);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return {s.name, static_cast<std::uint64_t>(std::hash<std::string>{}(text))};
}

// What the trained forest depends on (the cache key).
std::string TrainingKey(const ShareworkDetector::Impl& m, const TrainingRenderer& renderer, const SensorPreset& sensor) {
  const CameraIntrinsics& k = renderer.Options().intrinsics;
  nlohmann::json j = {{"voxel", m.seg.voxel_size_m}, {"subpixels", m.seg.subpixels},
                      {"canny", {m.seg.canny_low, m.seg.canny_high}}, {"closing", m.seg.closing_kernel_px},
                      {"min_area", m.seg.min_contour_area_px}, {"min_points", m.seg.min_segment_points},
                      {"min_voxel_points", m.seg.min_voxel_points},
                      {"roi", {m.seg.roi_center_m.x(), m.seg.roi_center_m.y(), m.seg.roi_size_m.x(), m.seg.roi_size_m.y()}},
                      {"z", {m.seg.z_min_m, m.seg.z_max_m}}, {"strategy", static_cast<int>(m.strategy)},
                      {"leaf", m.leaf_m}, {"trees", m.forest.trees}, {"depth", m.forest.max_depth},
                      {"placements", m.train_placements}, {"seed", m.seed},
                      {"rig", {m.mount_height_m, m.floor_x_m, m.floor_y_m, m.area_x_m, m.area_y_m}},
                      {"intrinsics", {k.width, k.height, k.fx, k.fy, k.cx, k.cy}}, {"version", 2}};  // 2: contour regions (FindItemContours)
  // The rejection rules enter the key only when changed: with the defaults no training
  // segment is dropped (the placements rest on the table, inside the ROI, under 1 m), so
  // the version-2 caches stay valid (train.placements_without_segment shows it).
  const SegmentationOptions defaults;
  if (m.seg.reject_roi_border != defaults.reject_roi_border || m.seg.reject_roi_ceiling != defaults.reject_roi_ceiling ||
      m.seg.max_base_height_m != defaults.max_base_height_m)
    j["reject"] = {m.seg.reject_roi_border, m.seg.reject_roi_ceiling, m.seg.max_base_height_m};
  // The sensor path only (the ideal path's key and caches are unchanged).
  if (!sensor.IsIdeal()) j["sensor"] = {SensorKey(sensor), m.train_preset};
  return j.dump();
}

}  // namespace

void TrainShareworkClassifier(ShareworkDetector::Impl& m, const std::string&, const ModelLibrary& library,
                              const TrainingRenderer& renderer) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<int> ids = library.Ids();
  m.classes = ids;
  if (ids.empty()) return;
  const bool use_cache = m.train_cache != "none";
  const SensorPreset sensor = TrainingSensor(m);
  m.stats.train_in_hall = !sensor.IsIdeal();
  std::filesystem::path dir;
  if (use_cache) dir = renderer.CachePath("sharework", TrainingKey(m, renderer, sensor), ids);
  const std::filesystem::path forest_file = dir / "forest.yml", stats_file = dir / "training.json";
  if (use_cache && std::filesystem::exists(forest_file) && std::filesystem::exists(stats_file)) {
    m.classifier->Load(forest_file);
    std::ifstream in(stats_file);
    const nlohmann::json j = nlohmann::json::parse(in);
    m.stats.train_placements = j.at("placements").get<int>();
    m.stats.train_segments = j.at("segments").get<int>();
    m.stats.train_placements_without_segment = j.at("without_segment").get<int>();
    m.stats.train_from_cache = true;
    m.stats.train_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return;
  }
  const std::size_t per = static_cast<std::size_t>(m.train_placements);
  std::vector<TrainingSample> samples(ids.size() * per);
  if (sensor.IsIdeal()) {
    const std::vector<Eigen::Isometry3d> rig = ShareworkTrainingRig(m);
    ParallelFor(samples.size(), m.threads, [&](std::size_t i) {
      samples[i] = Placement(m, renderer, rig, ids[i / per], static_cast<int>(i % per));
    });
  } else {
    const std::unique_ptr<TrainingHall> hall = MakeTrainingHall(m, library, renderer, sensor);
    std::vector<std::unique_ptr<Renderer>> renderers(ParallelWorkers(samples.size(), m.threads));
    ParallelForWorkers(samples.size(), m.threads, [&](std::size_t w, std::size_t i) {
      if (!renderers[w]) renderers[w] = std::make_unique<Renderer>(hall->library);
      samples[i] = HallPlacement(m, *hall, *renderers[w], ids[i / per], static_cast<int>(i % per));
    });
  }
  std::vector<std::vector<float>> descriptors;
  std::vector<int> labels;
  int without = 0;
  for (const TrainingSample& s : samples) {
    if (s.descriptors.empty()) ++without;
    for (const auto& d : s.descriptors) descriptors.push_back(d), labels.push_back(s.obj_id);
  }
  m.stats.train_placements = static_cast<int>(samples.size());
  m.stats.train_segments = static_cast<int>(samples.size()) - without;
  m.stats.train_placements_without_segment = without;
  if (!descriptors.empty()) m.classifier->Train(descriptors, labels);
  if (use_cache && m.classifier->Trained()) {
    m.classifier->Save(forest_file);
    std::ofstream(stats_file) << nlohmann::json{{"placements", m.stats.train_placements},
                                                {"segments", m.stats.train_segments},
                                                {"without_segment", without}}
                                     .dump();
  }
  m.stats.train_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace testbed
