#pragma once
// "sharework": paper 004's multi-camera item segmentation and classification (SHAREWORK,
// Sensors 2021) as a Detector.
//
// LearnBackground (per scene): one rg-chromaticity MOG2 background per rig camera over
// the background captures, then frozen, with the flicker filter (background_model.h);
// with `extrinsics` = "charuco" the cameras are also calibrated to ChArUco boards
// rendered into their views (charuco_calibration.h) and the pipeline uses the estimated
// extrinsics from then on.
// Detect (Sequential: captures in time order): the arriving capture is the pivot of the
// approximate-time scheme; each rig camera contributes its foreground frame nearest in
// time; foreground points are merged into the fixed 10 cm world voxel grid, projected
// onto the ground plane over the ROI with 16 sub-pixels, Canny (40, 80), elliptic
// closing (2), Suzuki-Abe contours, back-projection, segments of >= 50 points
// (pipeline.h); each segment is classified (ESF + random forest, classifier.h) and
// returned as a mask in the capture's image (its own foreground pixels of the segment),
// a box, the world centroid and the class.
// Train: the paper's own-data loop: each target item placed, rotated and moved on the
// table before the four rig cameras, its merged cloud segmented by the same stages, the
// segments' descriptors train the forest (cached). With the ideal sensor the item is
// rendered alone (TrainingRenderer views); with any other sensor of the run
// (RunSensorAware, parameter train_sensor) it lies on the table of the empty hall of
// `train_preset` and is captured through that sensor (faithful stereo for zed_2k), so the
// forest learns the segments the run's cameras produce.
//
// OpenCV and PCL stay in the .cc files of detectors/workspace/.
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"
#include "detectors/run_sensor.h"

namespace testbed {

const std::vector<ParamSpec>& ShareworkParamSpecs();

class ShareworkDetector : public Detector, public RunSensorAware {
 public:
  explicit ShareworkDetector(DetectorParams params);
  ~ShareworkDetector() override;

  std::string Name() const override { return "sharework"; }
  std::string Description() const override;
  const DetectorParams& Params() const override { return params_; }
  void Train(const ModelLibrary& library, const TrainingRenderer& renderer) override;
  Detections Detect(const Capture& capture) const override;
  BackgroundRequest Background() const override;
  void LearnBackground(int scene_id, const std::vector<Capture>& empty_frames) override;
  bool Sequential() const override { return true; }
  std::string StatisticsJson() const override;
  void SetRunSensor(const SensorPreset& sensor) override;

  struct Impl;

 private:
  // One background capture of a scene of `total_frames` (the first starts the scene's
  // models, the last freezes them).
  void LearnBackgroundFrame(int scene_id, const Capture& frame, int total_frames);
  DetectorParams params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed
