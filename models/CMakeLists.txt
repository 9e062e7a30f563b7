# models: meshes, textures, CAD loading (assimp, tinygltf), procedural objects, library.
add_library(testbed_models
  mesh.cc
  model_io.cc
  model_library.cc
  procedural.cc
)
target_include_directories(testbed_models PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(testbed_models
  PUBLIC Eigen3::Eigen
  PRIVATE assimp::assimp TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
          opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(testbed_models PRIVATE
  TESTBED_ASSETS_DIR="${TESTBED_ASSETS_DIR}" TESTBED_SHARED_DIR="${TESTBED_SHARED_DIR}")
