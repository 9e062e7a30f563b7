cmake_minimum_required(VERSION 3.20)
# VERSION: raised whenever the bytes a run writes change (it is part of a run's identity,
# tools/loop/run_identity.h, so a resumed run never mixes two versions' output).
project(testbed VERSION 0.11.0 LANGUAGES C CXX)

# Simulation-backed synthetic testbed for 3D object detection.
# Layering (arrows = may link): core -> models -> scenes -> sim -> detectors -> eval -> tools.

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # The tests' precompiled header (tests/CMakeLists.txt) is cached only with this sloppiness.
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
      ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# lld links a PCL-heavy test in 0.5 s of CPU where GNU ld takes 10 s; with about 100 test
# executables that is minutes of a cold build. GNU ld stays the fallback.
include(CheckLinkerFlag)
check_linker_flag(CXX "-fuse-ld=lld" TESTBED_HAVE_LLD)
if(TESTBED_HAVE_LLD)
  add_link_options(-fuse-ld=lld)
endif()

option(TESTBED_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TESTBED_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d flann
             aruco ml video)
find_package(assimp REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 QUIET)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(Threads REQUIRED)
# PCL (point-cloud filters, features, RANSAC, ICP and meshing of the detectors) and
# OpenSSL (SHA-1 cache keys) are used only inside detectors/*.cc: their headers stay out
# of every public header.
find_package(PCL 1.10 REQUIRED COMPONENTS common filters kdtree search features
             sample_consensus segmentation surface registration)
find_package(OpenSSL REQUIRED)

# Where the shipped assets live, real models included (overridable at run time with
# TESTBED_ASSETS).
set(TESTBED_ASSETS_DIR ${CMAKE_SOURCE_DIR}/assets)

add_subdirectory(core)
add_subdirectory(models)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(detectors)
add_subdirectory(eval)
add_subdirectory(tools)
include(cmake/install.cmake)  # cmake --install: libraries, headers, testbed, assets, testbedConfig.cmake

if(TESTBED_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

# The Python module (python/README.md): only where pybind11 and the Python 3 headers are.
# Debian's interpreter first: python3-numpy / python3-torch are installed for it.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
if(Python3_FOUND AND pybind11_FOUND)
  add_subdirectory(python)
else()
  message(STATUS "python: pybind11 or the Python 3 headers not found: the Python module is skipped "
                 "(Debian: pybind11-dev python3-dev)")
endif()

if(TESTBED_BUILD_TESTS)
  # The CMake package: install, build an out-of-tree detector plug-in, run it (tests/package/).
  if(NOT Python3_EXECUTABLE)
    set(Python3_EXECUTABLE python3)
  endif()
  add_test(NAME package.out_of_tree_detector
           COMMAND ${CMAKE_SOURCE_DIR}/tests/package/package_test.sh ${CMAKE_COMMAND} ${CMAKE_BINARY_DIR}
                   ${CMAKE_SOURCE_DIR} ${Python3_EXECUTABLE})
  set_tests_properties(package.out_of_tree_detector PROPERTIES TIMEOUT 120)
endif()
