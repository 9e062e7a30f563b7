#pragma once
// Resolves the --sensor flag of render / generate: a preset name (assets/sensors/NAME.json,
// "ideal" built in) or a path to a preset JSON file (sim/sensor.h).
#include <stdexcept>
#include <string>
#include <vector>

#include "scenes/scene.h"
#include "sim/sensor.h"

namespace testbed {

inline std::vector<std::string> AvailableSensors() { return ListSensorPresets(); }

// Replaces the sensor model of every camera. Loads (and so fully validates) the preset
// first: an unknown name throws naming the valid choices, a bad file names the field.
inline void ApplySensor(const std::string& sensor, std::vector<CameraSpec>& cameras) {
  if (sensor.empty()) return;
  try {
    LoadSensorPreset(sensor);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("--sensor: ") + e.what());
  }
  for (auto& c : cameras) c.sensor = sensor;
}

}  // namespace testbed
