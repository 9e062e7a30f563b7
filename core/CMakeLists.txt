# core: what every module needs once: the strict JSON reader, the parallel loop (TBB),
# SHA-1 (OpenSSL), counter-based random streams, asset paths. Below models.
add_library(testbed_core
  asset_paths.cc
  camera.cc
  json_reader.cc
  parallel.cc
  sha1.cc
)
target_include_directories(testbed_core PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
target_link_libraries(testbed_core
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE TBB::tbb OpenSSL::Crypto)
# Only asset_paths.cc sees the path (keeps every other object file cacheable by ccache
# across checkouts).
set_source_files_properties(asset_paths.cc PROPERTIES
  COMPILE_DEFINITIONS TESTBED_ASSETS_DIR="${TESTBED_ASSETS_DIR}")
