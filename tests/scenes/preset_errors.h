#pragma once
// Test helpers for tests/scenes: the message ParsePreset throws for a preset document,
// and the check that it names the JSON path and the broken constraint.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "scenes/preset.h"

namespace testbed {
namespace scenes_test {

// ParsePreset's SceneError message for `j` (as "p.json"), "" if it parses.
inline std::string PresetError(const nlohmann::json& j) {
  try {
    ParsePreset(j.dump(), "p.json");
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

// Expects "p.json: PATH: ..." containing `words`.
inline void ExpectPresetError(const nlohmann::json& j, const std::string& path,
                              const std::string& words) {
  const std::string msg = PresetError(j);
  ASSERT_FALSE(msg.empty()) << "expected an error at " << path;
  EXPECT_EQ(msg.rfind("p.json: " + path + ": ", 0), 0u) << msg;
  EXPECT_NE(msg.find(words), std::string::npos) << msg;
}

}  // namespace scenes_test
}  // namespace testbed
