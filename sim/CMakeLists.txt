# sim: Embree ray caster, exact ground truth, OSMesa rasteriser, BOP dataset I/O.
add_library(testbed_sim
  renderer.cc            # Embree renderer + ground truth
  gl_rasterizer.cc       # OSMesa cross-check / preview rasteriser
  bop_dataset.cc         # BOP writer and reader
)
target_include_directories(testbed_sim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_sim
  PUBLIC testbed_models testbed_scenes opencv_core
  PRIVATE embree TBB::tbb PkgConfig::OSMESA nlohmann_json::nlohmann_json
          opencv_imgproc opencv_imgcodecs Threads::Threads)
