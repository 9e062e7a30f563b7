#include "core/asset_paths.h"

#include <cstdlib>

namespace testbed {

std::filesystem::path AssetsDir() {
  const char* v = std::getenv("TESTBED_ASSETS");
  if (v && *v) return std::filesystem::path(v);
  return std::filesystem::path(TESTBED_ASSETS_DIR);
}

}  // namespace testbed
