# models: meshes, textures, CAD loading (assimp, tinygltf), procedural objects, library.
add_library(testbed_models
  mesh.cc
  model_io.cc
  assimp_reader.cc
  ply_reader.cc
  obj_reader.cc
  gltf_io.cc
  manifest.cc
  model_info.cc
  model_library.cc
  primitives.cc
  label_art.cc
  textures.cc
  image_decode.cc
  procedural.cc
  sharework_items.cc
  shape_catalogue.cc
)
target_include_directories(testbed_models PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
# tiny_gltf.h includes <stb_image.h>, which Debian installs under /usr/include/stb.
find_path(STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb)
if(STB_INCLUDE_DIR)
  target_include_directories(testbed_models SYSTEM PRIVATE ${STB_INCLUDE_DIR})
endif()
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
target_link_libraries(testbed_models
  PUBLIC testbed_core Eigen3::Eigen
  PRIVATE PNG::PNG JPEG::JPEG
  PRIVATE TinyGLTF::TinyGLTF assimp::assimp nlohmann_json::nlohmann_json
          opencv_core opencv_imgproc opencv_imgcodecs)
