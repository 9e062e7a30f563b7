// The real models shipped in assets/models/real load through their manifests with the
// triangle counts and bounding-box sizes stated in SOURCES.md.
#include <gtest/gtest.h>

#include <chrono>
#include <ctime>
#include <filesystem>

#include "models/model_io.h"
#include "models/model_library.h"
#include "tests/test_paths.h"

namespace testbed {
namespace {

struct Expected {
  int id;
  const char* name;
  std::size_t triangles;
  double sx, sy, sz;  // metres
  bool textured;
};

// From assets/models/real/SOURCES.md (sizes converted to metres).
const Expected kExpected[] = {
    {101, "ycb_cracker_box", 16384, 0.072, 0.164, 0.213, true},
    {102, "ycb_sugar_box", 16384, 0.050, 0.094, 0.176, true},
    {103, "ycb_tomato_soup_can", 16384, 0.068, 0.068, 0.102, true},
    {104, "ycb_mustard_bottle", 16384, 0.097, 0.067, 0.191, true},
    {105, "ycb_potted_meat_can", 16384, 0.102, 0.060, 0.084, true},
    {106, "ycb_bleach_cleanser", 16384, 0.102, 0.068, 0.251, true},
    {107, "ycb_bowl", 16384, 0.162, 0.161, 0.055, true},
    {108, "ycb_mug", 16384, 0.117, 0.093, 0.081, true},
    {109, "ycb_power_drill", 16384, 0.184, 0.188, 0.057, true},
    {110, "ycb_foam_brick", 16384, 0.053, 0.078, 0.051, true},
    {201, "tless_obj_04", 7374, 0.0400, 0.0400, 0.0780, false},
    {202, "tless_obj_05", 25614, 0.0855, 0.0482, 0.0531, false},
    {203, "tless_obj_06", 5700, 0.0805, 0.0450, 0.0500, false},
    {204, "tless_obj_07", 17102, 0.0900, 0.0447, 0.0308, false},
    {205, "tless_obj_13", 12774, 0.0400, 0.0400, 0.0460, false},
    {206, "tless_obj_19", 4692, 0.0655, 0.0765, 0.0470, false},
    {207, "tless_obj_20", 4692, 0.0830, 0.0755, 0.0470, false},
    {208, "tless_obj_25", 8846, 0.0672, 0.0431, 0.0426, false},
    {209, "tless_obj_30", 12184, 0.0480, 0.0480, 0.0304, false},
    {301, "khronos_avocado", 682, 0.043, 0.063, 0.028, true},
    {302, "stanford_bunny", 69451, 0.156, 0.154, 0.121, false},
};

std::filesystem::path RealDir() {
  return std::filesystem::path(TESTBED_SOURCE_DIR) / "assets" / "models" / "real";
}

TEST(RealModels, EachLoadsWithExpectedTrianglesAndSize) {
  ASSERT_TRUE(std::filesystem::is_directory(RealDir())) << RealDir();
  ModelLibrary lib;
  lib.AddFolder(std::filesystem::path(TESTBED_SOURCE_DIR) / "assets" / "models" / "real");
  EXPECT_EQ(lib.Ids().size(), std::size(kExpected));
  for (const Expected& e : kExpected) {
    SCOPED_TRACE(e.name);
    ASSERT_TRUE(lib.Contains(e.id));
    EXPECT_EQ(lib.IdOf(e.name), e.id);
    std::shared_ptr<const Model> m = lib.Get(e.id);
    std::string err;
    ASSERT_TRUE(m->mesh.IsValid(&err)) << err;
    // Loaders may drop a few degenerate faces, never more than 0.5 %.
    EXPECT_NEAR(static_cast<double>(m->mesh.NumTriangles()), static_cast<double>(e.triangles),
                0.005 * e.triangles);
    const Eigen::Vector3d size = m->info.size;
    const Eigen::Vector3d want(e.sx, e.sy, e.sz);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(size[k], want[k], 0.02 * want[k] + 0.0005) << "axis " << k;
    }
    EXPECT_EQ(m->textured, e.textured);
    if (e.textured) {
      ASSERT_FALSE(m->mesh.uvs.empty());
      bool has_texture = false;
      for (const Material& mat : m->mesh.materials) has_texture |= mat.texture && !mat.texture->empty();
      EXPECT_TRUE(has_texture);
    }
    EXPECT_GE(m->info.diameter, size.maxCoeff() - 1e-9);
    EXPECT_LE(m->info.diameter, size.norm() + 1e-9);
    // The same object from the library twice is the same shared instance.
    EXPECT_EQ(lib.Get(e.id).get(), m.get());
  }
}

TEST(RealModels, YcbLoadsWellUnderOneSecond) {
  const auto file = RealDir() / "ycb" / "003_cracker_box" / "textured.obj";
  ASSERT_TRUE(std::filesystem::exists(file)) << file;
  // Process CPU time, not wall time: a loaded machine (CI neighbours, ctest -j) must not
  // fail a check of this code's own cost.
  const std::clock_t c0 = std::clock();
  Mesh m = LoadMesh(file);
  const double s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  EXPECT_LT(s, 1.0) << "CPU seconds to load " << file;
  ASSERT_FALSE(m.materials.empty());
  ASSERT_TRUE(m.materials[0].texture);
  EXPECT_EQ(m.materials[0].texture->width, 4096);
  // The cracker box texture is mostly red/yellow/white: the mean is far from black.
  const auto& t = *m.materials[0].texture;
  double mean_r = 0;
  for (std::size_t i = 0; i < t.rgb.size(); i += 3 * 97) mean_r += t.rgb[i];
  mean_r /= static_cast<double>(t.rgb.size() / (3 * 97));
  EXPECT_GT(mean_r, 60.0);
}

TEST(RealModels, AvocadoNodeRotationIsApplied) {
  const auto file = RealDir() / "khronos-gltf" / "Avocado" / "Avocado.gltf";
  ASSERT_TRUE(std::filesystem::exists(file)) << file;
  Mesh m = LoadMesh(file);
  // The node rotates 180 deg about Y. The raw POSITION accessor's vertex mean is
  // (-0.00111, 0.03199, -0.00417); after the rotation x and z change sign.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : m.positions) mean += p.cast<double>();
  mean /= static_cast<double>(m.positions.size());
  EXPECT_EQ(m.positions.size(), 406u);
  EXPECT_NEAR(mean.x(), 0.0011146, 2e-5);
  EXPECT_NEAR(mean.y(), 0.0319864, 2e-5);
  EXPECT_NEAR(mean.z(), 0.0041737, 2e-5);
  const Eigen::AlignedBox3f box = m.BoundingBox();
  EXPECT_NEAR(box.sizes().y(), 0.063, 0.002);
  ASSERT_TRUE(m.materials[0].texture);
  EXPECT_EQ(m.materials[0].texture->width, 2048);
  ASSERT_EQ(m.uvs.size(), m.positions.size());
}

}  // namespace
}  // namespace testbed
