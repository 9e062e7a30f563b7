#include "core/asset_paths.h"

#include <cstdlib>
#include <system_error>

namespace testbed {

std::filesystem::path AssetsDir() {
  const char* v = std::getenv("TESTBED_ASSETS");
  if (v && *v) return std::filesystem::path(v);
  const std::filesystem::path built(TESTBED_ASSETS_DIR);
  std::error_code ec;
  if (std::filesystem::is_directory(built, ec)) return built;
  // An installed program whose checkout is gone: PREFIX/bin/testbed -> PREFIX/share/testbed/assets
  // (cmake/install.cmake).
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path installed = exe.parent_path().parent_path() / "share" / "testbed" / "assets";
  if (!ec && std::filesystem::is_directory(installed, ec)) return installed;
  return built;
}

}  // namespace testbed
