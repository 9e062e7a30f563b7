# eval: pose errors, BOP19 matching and Average Recall, results files. Never links detectors.
add_library(testbed_eval
  pose_error.cc
  bop_scoring.cc
  results_io.cc
)
target_include_directories(testbed_eval PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_eval
  PUBLIC testbed_sim testbed_models
  PRIVATE nlohmann_json::nlohmann_json opencv_core TBB::tbb)
