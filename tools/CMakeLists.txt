# tools: the `testbed` command (one dispatcher, thin commands over tools/loop) and benchmarks.
add_subdirectory(loop)

add_executable(testbed
  testbed.cc
  cmd_models.cc
  cmd_render.cc
  cmd_export_scene.cc
  cmd_realism.cc
  cmd_generate.cc
  cmd_merge.cc
  cmd_detect.cc
  cmd_eval.cc
  cmd_bench.cc
  cmd_bench_speed.cc
  cmd_sweep.cc
  cmd_experiment.cc
  cmd_report.cc
  cmd_view.cc
  cmd_runs.cc
  cmd_optimize.cc
)
target_include_directories(testbed PRIVATE ${CMAKE_SOURCE_DIR})
# Detector plug-ins (detectors/plugin.h) resolve testbed's symbols from this executable.
set_target_properties(testbed PROPERTIES ENABLE_EXPORTS ON)
target_link_libraries(testbed PRIVATE testbed_loop testbed_eval testbed_detectors testbed_sim testbed_scenes testbed_models
  CLI11::CLI11 nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs)

# The sensor fidelity table of assets/doc/SENSORS.md (issue 18): bin/sensor_fidelity.
add_executable(sensor_fidelity sensor_fidelity.cc)
target_include_directories(sensor_fidelity PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(sensor_fidelity PRIVATE testbed_sim testbed_models opencv_core opencv_imgproc opencv_imgcodecs)

if(TESTBED_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bench_render bench_render.cc)
  target_link_libraries(bench_render PRIVATE testbed_sim benchmark::benchmark opencv_calib3d)
  add_executable(bench_fast3d bench_fast3d.cc)
  target_link_libraries(bench_fast3d PRIVATE testbed_detectors testbed_scenes benchmark::benchmark opencv_core opencv_imgproc)
endif()
