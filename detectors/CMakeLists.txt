# detectors: the Detector interface and registry, captures (no ground truth), the
# training renderer, the gt-perturbed reference and the external adapter, pipelines.
add_library(testbed_detectors
  capture.cc
  detector.cc
  detector_params.cc
  external.cc
  gt_oracle.cc
  gt_perturbed.cc
  run_detector.cc
  training_renderer.cc
)
target_include_directories(testbed_detectors PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_detectors
  PUBLIC testbed_sim testbed_scenes testbed_models
  PRIVATE nlohmann_json::nlohmann_json opencv_core Threads::Threads)
