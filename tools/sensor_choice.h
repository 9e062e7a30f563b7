#pragma once
// Resolves the --sensor flag of render / generate. The sensor models of SENSORS.md
// plug in here; until then the only model is "ideal" (exact depth, clean colour).
#include <stdexcept>
#include <string>
#include <vector>

#include "scenes/scene.h"

namespace testbed {

inline std::vector<std::string> AvailableSensors() { return {"ideal"}; }

// Replaces the sensor model of every camera; throws naming the valid choices.
inline void ApplySensor(const std::string& sensor, std::vector<CameraSpec>& cameras) {
  if (sensor.empty()) return;
  bool known = false;
  std::string list;
  for (const auto& s : AvailableSensors()) {
    known |= s == sensor;
    list += (list.empty() ? "" : ", ") + s;
  }
  if (!known) throw std::invalid_argument("--sensor: unknown sensor preset '" + sensor +
                                          "' (available: " + list + ")");
  for (auto& c : cameras) c.sensor = sensor;
}

}  // namespace testbed
