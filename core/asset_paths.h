#pragma once
// Where the shipped inputs live: the assets/ folder of this checkout (sensor presets,
// scene presets, experiments, model manifests with the real models beside them).
// The environment variable TESTBED_ASSETS overrides it (an installed copy, a test's
// private folder).
#include <filesystem>

namespace testbed {

std::filesystem::path AssetsDir();

}  // namespace testbed
