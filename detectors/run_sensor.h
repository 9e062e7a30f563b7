#pragma once
// RunSensorAware: a detector whose training depends on the sensor model of the run's
// cameras. Paper 004 trains its classifier on segments its own pipeline produced with its
// own cameras, so a run with `--sensor zed_2k` must train on stereo segments, not on ideal
// depth. The closed loop (tools/loop/closed_loop.cc) tells such a detector the run's
// sensor (`--sensor`, else the preset camera's) before Train; a detector that is never
// told (testbed detect on a dataset, a caller's own loop) keeps its default. Kept out of
// detectors/detector.h so that only the detectors that need it see sim/sensor.h.
//
//   if (auto* a = dynamic_cast<RunSensorAware*>(detector.get())) a->SetRunSensor(sensor);
//   detector->Train(library, trainer);
#include "sim/sensor.h"

namespace testbed {

class RunSensorAware {
 public:
  virtual ~RunSensorAware() = default;
  // Called at most once, before Train.
  virtual void SetRunSensor(const SensorPreset& sensor) = 0;
};

}  // namespace testbed
