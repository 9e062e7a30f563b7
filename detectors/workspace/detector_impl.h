#pragma once
// ShareworkDetector's state (sharework_detector.cc: parameters, background, detection;
// training.cc: the own-segments training loop). Internal to detectors/workspace/.
#include <Eigen/Geometry>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "detectors/workspace/background_model.h"
#include "detectors/workspace/classifier.h"
#include "detectors/workspace/pipeline.h"
#include "detectors/workspace/sharework_detector.h"

namespace testbed {

struct ShareworkStats {
  // Training (own segments).
  int train_placements = 0, train_segments = 0, train_placements_without_segment = 0;
  double train_time_s = 0;
  bool train_from_cache = false;
  bool train_in_hall = false;  // the sensor path (placements in the hall, through the sensor)
  // Background.
  int background_scenes = 0, background_frames = 0;
  double background_learn_s = 0, flicker_fraction_sum = 0, roi_fraction_sum = 0;
  int background_cameras = 0;
  // Calibration (extrinsics = "charuco"), against the capture's extrinsics.
  int calibrated_cameras = 0, calibration_failures = 0;
  double calib_reprojection_px_sum = 0, calib_position_mm_sum = 0, calib_rotation_deg_sum = 0;
  double calib_position_mm_max = 0, calib_rotation_deg_max = 0, calibration_s = 0;
  // Detection.
  int captures = 0, captures_without_background = 0, frames_prefiltered = 0, cycles = 0;
  long long foreground_points = 0, segment_points = 0;
  int segments = 0, segments_dropped_small = 0, masks_empty = 0, cycle_cameras = 0;
  int segments_dropped_border = 0, segments_dropped_ceiling = 0, segments_dropped_floating = 0;
  double mog_s = 0, cloud_s = 0, voxel_s = 0, projection_s = 0, contours_s = 0, backprojection_s = 0,
         classify_s = 0, masks_s = 0, total_s = 0, sync_spread_max_s = 0;
};

struct ShareworkDetector::Impl {
  // Parameters.
  sharework::SegmentationOptions seg;
  sharework::BackgroundModelOptions bg;
  sharework::ClassifierOptions forest;
  sharework::MultiViewStrategy strategy = sharework::MultiViewStrategy::kConcatVoxel;
  double leaf_m = 0.01;
  int background_frames = 1000;
  double background_flicker_std = 0.02;
  bool background_stream = true;
  std::uint64_t seed = 0;
  int threads = 0;
  bool classify = true;
  int train_placements = 12;
  double mount_height_m = 1.8, floor_x_m = 8, floor_y_m = 5, area_x_m = 1.4, area_y_m = 0.7;
  std::string extrinsics = "given";
  std::string board = "large";
  double sync_max_age_s = 0;
  int mask_dilate_px = 0;
  std::string debug_dir;  // "" = no stage images
  std::string train_cache;  // "" = default cache root; "none" = no cache
  std::string train_sensor = "run";  // "run" = run_sensor (else ideal), or a sensor preset name / file
  std::string train_preset = "shopfloor_items";  // the hall of the sensor-path training placements
  std::optional<SensorPreset> run_sensor;  // RunSensorAware::SetRunSensor

  std::unique_ptr<sharework::SegmentClassifier> classifier;
  std::vector<int> classes;

  struct CameraState {
    std::string name;
    Eigen::Isometry3d given_world_from_cam = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d used_world_from_cam = Eigen::Isometry3d::Identity();
    std::unique_ptr<sharework::CameraBackground> background;
    std::deque<sharework::ForegroundFrame> recent;  // newest last
  };
  struct SceneState {
    std::vector<CameraState> cameras;
    bool background_done = false;  // every camera's model frozen (Finish)
  };
  std::map<int, SceneState> scenes;
  mutable std::mutex mutex;  // scenes' recent frames and stats (Detect is const)
  mutable ShareworkStats stats;
};

// training.cc: the own-segments loop of section 5.1 (fills impl.classifier, stats).
void TrainShareworkClassifier(ShareworkDetector::Impl& impl, const std::string& params_json,
                              const ModelLibrary& library, const TrainingRenderer& renderer);
// The four corner cameras of the shop floor rig looking at the table centre (the
// training rig; scenes/rigs.h ShopFloorRig).
std::vector<Eigen::Isometry3d> ShareworkTrainingRig(const ShareworkDetector::Impl& impl);

}  // namespace testbed
