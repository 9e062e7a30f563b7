# detectors: the Detector interface and registry, captures (no ground truth), pipelines.
add_library(testbed_detectors
  detector.cc
)
target_include_directories(testbed_detectors PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_detectors
  PUBLIC testbed_sim testbed_models
  PRIVATE nlohmann_json::nlohmann_json opencv_core)
