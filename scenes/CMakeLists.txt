# scenes: scene description, JSON scene files and presets, generators, view samplers.
add_library(testbed_scenes
  scene.cc
  scene_io.cc
  json_reader_internal.cc
  generators.cc
)
target_include_directories(testbed_scenes PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_scenes
  PUBLIC testbed_models Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)
