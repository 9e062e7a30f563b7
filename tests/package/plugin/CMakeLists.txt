# A detector in its own repository (python/README.md "A detector in your own repository"):
# built against an installed testbed package and run by `testbed bench --plugin`.
cmake_minimum_required(VERSION 3.20)
project(tiny_detector LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(testbed REQUIRED)  # any version; a real plug-in names the one it was written for
# A MODULE library linking only testbed::plugin (headers and their header-only dependencies):
# every testbed symbol comes from the `testbed` executable that loads it.
add_library(tiny_detector MODULE tiny_detector.cc)
target_link_libraries(tiny_detector PRIVATE testbed::plugin)

# A program of yours linking the static libraries (their dependencies come with the targets).
add_executable(tiny_render tiny_render.cc)
target_link_libraries(tiny_render PRIVATE testbed::sim)
