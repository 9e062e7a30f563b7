# scenes: scene description, JSON scene files and presets, generators, view samplers,
# camera rigs, physics settling (Bullet: PRIVATE, never in a public header).
find_package(Bullet REQUIRED)
add_library(testbed_scenes
  scene.cc
  scene_io.cc
  scene_json.cc
  preset.cc
  generators.cc
  physics.cc
  rigs.cc
  props.cc
  places.cc
)
target_include_directories(testbed_scenes PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
target_include_directories(testbed_scenes SYSTEM PRIVATE ${BULLET_INCLUDE_DIRS})
target_link_libraries(testbed_scenes
  PUBLIC testbed_models Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json ${BULLET_LIBRARIES})
