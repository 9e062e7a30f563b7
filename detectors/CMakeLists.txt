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
# The papers' pipelines, one folder each (detectors/NAME/*.cc): 000 edgelets and vfh,
# 001 fast3d and rococo, 002 local_shape, 003 tod, 004 workspace; the field's baselines
# (issue 16) ppf and linemod.
foreach(pipeline edgelets vfh fast3d rococo local_shape tod workspace ppf linemod)
  file(GLOB pipeline_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${pipeline}/*.cc)
  target_sources(testbed_detectors PRIVATE ${pipeline_sources})
endforeach()
target_include_directories(testbed_detectors SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(testbed_detectors PRIVATE ${PCL_DEFINITIONS})
target_include_directories(testbed_detectors PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
target_link_libraries(testbed_detectors
  PUBLIC testbed_sim testbed_scenes testbed_models
  PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_features2d
          opencv_flann opencv_calib3d opencv_aruco opencv_ml opencv_video
          opencv_surface_matching opencv_rgbd
          ${PCL_LIBRARIES} Threads::Threads)
