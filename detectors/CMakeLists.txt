# detectors: the Detector interface and registry, captures (no ground truth), the
# training renderer, the gt-perturbed reference and the external adapter, pipelines.
add_library(testbed_detectors
  background.cc
  capture.cc
  detector.cc
  detector_params.cc
  external.cc
  gt_oracle.cc
  gt_perturbed.cc
  run_detector.cc
  training_renderer.cc
)
# Paper 003's TOD / CLUTSEG pipeline (detectors/tod/*.cc, registered as "tod").
file(GLOB TESTBED_TOD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tod/*.cc)
target_sources(testbed_detectors PRIVATE ${TESTBED_TOD_SOURCES})
target_include_directories(testbed_detectors SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(testbed_detectors PRIVATE ${PCL_DEFINITIONS})
target_include_directories(testbed_detectors PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_detectors
  PUBLIC testbed_sim testbed_scenes testbed_models
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_features2d
          opencv_flann opencv_calib3d ${PCL_LIBRARIES} Threads::Threads)
