# The checkout and binary paths, in one object file (tests/test_paths.h).
add_library(testbed_test_paths STATIC test_paths.cc)
target_include_directories(testbed_test_paths PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(testbed_test_paths PRIVATE
  TESTBED_SOURCE_DIR_VALUE="${CMAKE_SOURCE_DIR}" TESTBED_BIN_DIR_VALUE="${CMAKE_BINARY_DIR}/bin")

# One precompiled header for every test: GoogleTest, nlohmann/json, Eigen and OpenCV's core
# are parsed once for the ~100 test executables, not once in each (a third of a test's
# compile time in CI's cold build). The tests still include what they use.
add_executable(testbed_test_pch pch_host.cc)
target_link_libraries(testbed_test_pch PRIVATE GTest::gtest GTest::gtest_main opencv_core
                      nlohmann_json::nlohmann_json Eigen3::Eigen)
set(testbed_test_pch_headers <gtest/gtest.h> <nlohmann/json.hpp> <opencv2/core.hpp> <Eigen/Dense>
    <Eigen/Geometry>)
target_precompile_headers(testbed_test_pch PRIVATE ${testbed_test_pch_headers})
# The detectors' tests compile with PCL's usage requirements (-fPIC, Qt and Boost defines),
# which a header precompiled without them does not match: they get their own.
add_executable(testbed_test_pch_pcl pch_host.cc)
target_link_libraries(testbed_test_pch_pcl PRIVATE GTest::gtest GTest::gtest_main opencv_core
                      nlohmann_json::nlohmann_json Eigen3::Eigen ${PCL_LIBRARIES})
target_include_directories(testbed_test_pch_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_precompile_headers(testbed_test_pch_pcl PRIVATE ${testbed_test_pch_headers})
set_target_properties(testbed_test_pch testbed_test_pch_pcl PROPERTIES
                      RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

# One GoogleTest executable per *_test.cc file; each module folder links its library.
# Extra arguments are system include folders (PCL's, for the detectors' tests). A test
# named *_cli_test runs the testbed binary, so it builds it first.
function(testbed_add_tests folder libs)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  foreach(src ${srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    if(ARGN)
      target_precompile_headers(${name} REUSE_FROM testbed_test_pch_pcl)
    else()
      target_precompile_headers(${name} REUSE_FROM testbed_test_pch)
    endif()
    target_link_libraries(${name} PRIVATE ${libs} testbed_test_paths GTest::gtest GTest::gtest_main)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    if(ARGN)
      target_include_directories(${name} SYSTEM PRIVATE ${ARGN})
    endif()
    if(name MATCHES "_cli_test$")
      add_dependencies(${name} testbed)
    endif()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endforeach()
endfunction()

testbed_add_tests(core "testbed_core")
testbed_add_tests(models "testbed_models;opencv_core;opencv_imgcodecs;opencv_imgproc;opencv_features2d")
testbed_add_tests(scenes "testbed_scenes;nlohmann_json::nlohmann_json")
testbed_add_tests(sim "testbed_sim;opencv_core;opencv_imgcodecs;opencv_imgproc;opencv_calib3d;nlohmann_json::nlohmann_json")
testbed_add_tests(tools "testbed_sim;testbed_eval;opencv_core;nlohmann_json::nlohmann_json")

testbed_add_tests(eval "testbed_eval;opencv_core;nlohmann_json::nlohmann_json")
testbed_add_tests(detectors "testbed_detectors;testbed_eval;opencv_core;opencv_imgproc;opencv_imgcodecs;opencv_features2d;opencv_calib3d;opencv_aruco;opencv_ml;opencv_video;nlohmann_json::nlohmann_json;${PCL_LIBRARIES}"
                  ${PCL_INCLUDE_DIRS})
testbed_add_tests(loop "testbed_loop;opencv_core;nlohmann_json::nlohmann_json")

# The scene export test reads its glTF back with tinygltf (sim/scene_gltf.h).
if(TARGET photoreal_test)
  target_link_libraries(photoreal_test PRIVATE TinyGLTF::TinyGLTF)
  if(STB_INCLUDE_DIR)
    target_include_directories(photoreal_test SYSTEM PRIVATE ${STB_INCLUDE_DIR})
  endif()
endif()

# The tests that run the testbed binary (or datasets it writes) build it first.
foreach(t merge_presets_test cluster_script_test generate_memory_test breakdown_scene_stats_test)
  if(TARGET ${t})
    add_dependencies(${t} testbed)
  endif()
endforeach()
