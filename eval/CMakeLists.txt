# eval: pose errors, BOP19 matching and Average Recall, results files. Never links detectors.
find_package(SQLite3 REQUIRED)
add_library(testbed_eval
  pose_error.cc
  bop_scoring.cc
  results_io.cc
  measure_functions.cc
  dataset_scoring.cc
  place_scoring.cc
  scores_json.cc
  score_registry.cc
  experiment_db.cc
  experiment_db_pg.cc
  report.cc
  report_optimize.cc
  report_html.cc
  report_experiment.cc
  dataset_view.cc
  sweep.cc
)
target_include_directories(testbed_eval PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
target_link_libraries(testbed_eval
  PUBLIC testbed_sim testbed_models testbed_core
  PRIVATE nlohmann_json::nlohmann_json opencv_core TBB::tbb
          SQLite::SQLite3 opencv_imgproc opencv_imgcodecs)
# The experiment database's PostgreSQL backend (postgresql:// URLs): only with libpq
# (Debian libpq-dev); without it a URL is a one-line error naming the package.
find_package(PostgreSQL QUIET)
if(PostgreSQL_FOUND)
  target_compile_definitions(testbed_eval PRIVATE TESTBED_HAVE_LIBPQ=1)
  target_link_libraries(testbed_eval PRIVATE PostgreSQL::PostgreSQL)
  message(STATUS "experiment database: PostgreSQL backend on (libpq ${PostgreSQL_VERSION_STRING})")
else()
  message(STATUS "experiment database: PostgreSQL backend off (libpq not found: apt-get install libpq-dev)")
endif()
# The report's default npm folder (eval/report.cc CheckoutNpmDir), absolute.
set_source_files_properties(report.cc PROPERTIES
  COMPILE_DEFINITIONS TESTBED_CHECKOUT_NPM_DIR="${CMAKE_SOURCE_DIR}/third_party/npm")
