// Model info (exact diameter), the library and strict manifest parsing.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "models/model_io.h"
#include "models/model_library.h"
#include "models/procedural.h"
#include "core/json_error.h"
#include "core/random.h"
#include "core/asset_paths.h"

namespace testbed {
namespace {
namespace fs = std::filesystem;

double BruteDiameter(const Mesh& m) {
  double best = 0;
  for (std::size_t i = 0; i < m.positions.size(); ++i)
    for (std::size_t j = i + 1; j < m.positions.size(); ++j)
      best = std::max(best, (m.positions[i].cast<double>() - m.positions[j].cast<double>()).norm());
  return best;
}

Mesh PointMesh(std::vector<Eigen::Vector3f> pts) {
  Mesh m;
  m.positions = std::move(pts);
  m.normals.assign(m.positions.size(), Eigen::Vector3f::UnitZ());
  for (std::size_t i = 0; i + 2 < m.positions.size(); i += 3)
    m.triangles.emplace_back(static_cast<int>(i), static_cast<int>(i + 1), static_cast<int>(i + 2));
  m.materials.push_back(Material{});
  return m;
}

TEST(ModelInfo, DiameterExactAgainstBruteForceOnRandomShapes) {
  RandomStream rng(42);
  for (int trial = 0; trial < 60; ++trial) {
    const int n = rng.UniformInt(2, 1500);
    const int kind = trial % 4;
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < n; ++i) {
      Eigen::Vector3d p(rng.Normal(), rng.Normal(), rng.Normal());
      if (kind == 1) p.normalize();                     // sphere: worst case for pruning
      if (kind == 2) p = p.cwiseProduct(Eigen::Vector3d(3, 1, 0.2));  // flat ellipsoid
      if (kind == 3) p = Eigen::Vector3d(rng.UniformInt(0, 3), rng.UniformInt(0, 3), rng.UniformInt(0, 3));  // ties
      pts.push_back((p * rng.Uniform(0.01, 1.0)).cast<float>());
    }
    const Mesh m = PointMesh(pts);
    EXPECT_DOUBLE_EQ(ComputeModelInfo(m).diameter, BruteDiameter(m)) << "trial " << trial << " n " << n;
  }
}

TEST(ModelInfo, DiameterOfBuiltinsMatchesBruteForce) {
  for (const Model& m : BuiltinModels()) {
    EXPECT_DOUBLE_EQ(m.info.diameter, BruteDiameter(m.mesh)) << m.name;
  }
}

TEST(ModelInfo, SeventyThousandSphereVerticesWellUnderASecond) {
  RandomStream rng(7);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 70000; ++i) {
    pts.push_back(Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized().cast<float>() * 0.1f);
  }
  const Mesh m = PointMesh(pts);
  const auto t0 = std::chrono::steady_clock::now();
  const ModelInfo info = ComputeModelInfo(m);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 1.0);
  EXPECT_NEAR(info.diameter, 0.2, 1e-3);
  EXPECT_LE(info.diameter, 0.2 + 1e-6);
}

TEST(ModelInfo, BoundingBox) {
  const Mesh m = PointMesh({{-1, 2, 3}, {4, -5, 6}, {0, 0, -7}});
  const ModelInfo info = ComputeModelInfo(m);
  EXPECT_TRUE(info.min.isApprox(Eigen::Vector3d(-1, -5, -7)));
  EXPECT_TRUE(info.size.isApprox(Eigen::Vector3d(5, 7, 13)));
}

TEST(ModelLibrary, BuiltinHasFiftyEightModelsAndLooksUpByName) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const std::vector<int> ids = lib.Ids();
  ASSERT_EQ(ids.size(), 58u);  // 1-17, paper 002's shapes 18-49 and paper 004's items 50-58
  EXPECT_EQ(ids.front(), 1);
  EXPECT_EQ(ids[16], 17);
  EXPECT_EQ(ids.back(), 58);
  EXPECT_EQ(lib.IdOf("tea_box_peach"), 17);
  EXPECT_EQ(lib.IdOf("wrench"), lib.Get(lib.IdOf("wrench"))->id);
  EXPECT_THROW(lib.IdOf("nope"), std::out_of_range);
  try {
    lib.Get(999);
    FAIL();
  } catch (const std::out_of_range& e) {
    EXPECT_EQ(std::string(e.what()), "unknown model id 999");
  }
  EXPECT_FALSE(lib.Contains(0));
  EXPECT_TRUE(lib.Contains(3));
  const auto entries = lib.Entries();
  EXPECT_EQ(entries[0].id, 1);
  EXPECT_TRUE(entries[0].textured);
}

TEST(ModelLibrary, AddRejectsDuplicates) {
  ModelLibrary lib = ModelLibrary::Builtin();
  Model m = *lib.Get(12);
  EXPECT_THROW(lib.Add(m), std::invalid_argument);  // id
  m.id = 77;
  EXPECT_THROW(lib.Add(m), std::invalid_argument);  // name
  m.name = "block_copy";
  lib.Add(m);
  EXPECT_EQ(lib.IdOf("block_copy"), 77);
  ModelLibrary moved = std::move(lib);
  EXPECT_TRUE(moved.Contains(77));
}

class ManifestTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("testbed_manifest_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "meshes");
    Mesh box = MakeBox(Eigen::Vector3f(100, 50, 20));  // millimetres
    SavePly(box, dir_ / "meshes" / "part.ply", 1.0);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& json) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << json;
    return p;
  }
  // Expects AddManifest to throw "MANIFEST: /json/path: ..." (the core reader's form)
  // whose constraint contains the text `what`.
  void ExpectError(const std::string& json, const std::string& path, const std::string& what) {
    const fs::path p = Write("bad.json", json);
    ModelLibrary lib;
    try {
      lib.AddManifest(p);
      ADD_FAILURE() << "no exception for " << json;
    } catch (const JsonError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(p.string() + ": " + path + ": ", 0), 0u) << msg;
      EXPECT_EQ(e.json_path(), path) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
  }
  fs::path dir_;
};

TEST_F(ManifestTest, GoodManifestLoadsLazilyWithUnitsAndSymmetries) {
  Write("part.json", R"({"id": 500, "name": "test_part", "file": "meshes/part.ply", "units": "mm",
    "category": "part", "textured": false, "licence": "CC0 1.0",
    "symmetries_discrete": [[-1,0,0,0, 0,-1,0,0, 0,0,1,0, 0,0,0,1]],
    "symmetries_continuous": [{"axis": [0,0,2], "offset": [0,0,0]}]})");
  ModelLibrary lib;
  lib.AddFolder(dir_);
  ASSERT_TRUE(lib.Contains(500));
  EXPECT_EQ(lib.Entries()[0].category, "part");
  const auto m = lib.Get(500);
  EXPECT_NEAR(m->info.size.x(), 0.1, 1e-6);
  EXPECT_NEAR(m->info.diameter, std::sqrt(0.01 + 0.0025 + 0.0004), 1e-6);
  ASSERT_EQ(m->info.symmetries_discrete.size(), 1u);
  EXPECT_NEAR(m->info.symmetries_discrete[0].linear()(0, 0), -1.0, 1e-12);
  ASSERT_EQ(m->info.symmetries_continuous.size(), 1u);
  EXPECT_NEAR(m->info.symmetries_continuous[0].axis.z(), 1.0, 1e-12);
  EXPECT_EQ(lib.Get(500).get(), m.get());
}

TEST_F(ManifestTest, ConcurrentGetLoadsOnce) {
  Write("part.json", R"({"id": 5, "name": "p", "file": "meshes/part.ply", "scale": 0.001})");
  ModelLibrary lib;
  lib.AddFolder(dir_);
  std::vector<const Model*> seen(8);
  std::vector<std::thread> threads;
  for (int i = 0; i < 8; ++i) threads.emplace_back([&, i] { seen[i] = lib.Get(5).get(); });
  for (auto& t : threads) t.join();
  for (const Model* p : seen) EXPECT_EQ(p, seen[0]);
}

TEST_F(ManifestTest, BadFieldsAreNamed) {
  const std::string f = R"("file": "meshes/part.ply")";
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(, "units": "km"})", "/units",
              "must be one of m, cm, mm, got 'km'");
  ExpectError(R"({"id": -3, "name": "a", )" + f + R"(, "units": "m"})", "/id", "positive integer");
  ExpectError(R"({"id": "7", "name": "a", )" + f + R"(, "units": "m"})", "/id", "positive integer");
  ExpectError(R"({"name": "a", )" + f + R"(, "units": "m"})", "/id", "required key missing");
  ExpectError(R"({"id": 1, "name": "Bad Name", )" + f + R"(, "units": "m"})", "/name", "snake_case");
  ExpectError(R"({"id": 1, "name": "a", "file": "meshes/none.ply", "units": "m"})", "/file", "no such file");
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(})", "/units", "required key missing");
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(, "units": "m", "scale": 2})", "/scale", "not both");
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(, "scale": 0})", "/scale", "positive");
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(, "units": "m", "textured": "yes"})", "/textured", "true or false");
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(, "units": "m", "colour": 3})", "/colour", "unknown key");
  ExpectError(R"({"id": 1, "name": "a", )" + f + R"(, "units": "m", "symmetries_discrete": [[1,0,0]]})",
              "/symmetries_discrete/0", "16 numbers");
  ExpectError(R"({"id": 1, "name": "a", )" + f +
                  R"(, "units": "m", "symmetries_discrete": [[2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]]})",
              "/symmetries_discrete/0", "rotation");
  ExpectError(R"({"id": 1, "name": "a", )" + f +
                  R"(, "units": "m", "symmetries_continuous": [{"axis": [0,0,0]}]})",
              "/symmetries_continuous/0/axis", "zero");
  ExpectError(R"({"id": 1, "name": "a", )" + f +
                  R"(, "units": "m", "symmetries_continuous": [{"axis": [0,1]}]})",
              "/symmetries_continuous/0/axis", "3 numbers");
  ExpectError(R"({"id": 1, "id": 2, "name": "a", )" + f + R"(, "units": "m"})", "/id", "duplicate key");
}

TEST_F(ManifestTest, InvalidJsonAndDuplicatesNameTheManifest) {
  const fs::path p = Write("broken.json", "{ \"id\": 1, ");
  ModelLibrary lib;
  try {
    lib.AddManifest(p);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos) << e.what();
  }
  ModelLibrary builtin = ModelLibrary::Builtin();
  const fs::path d = Write("dup.json", R"({"id": 3, "name": "x", "file": "meshes/part.ply", "units": "mm"})");
  try {
    builtin.AddManifest(d);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(d.string() + ": /id: duplicate model id 3"), std::string::npos)
        << e.what();
  }
}

TEST(ModelLibrary, DefaultHasBuiltinsAndTheShippedRealModels) {
  const ModelLibrary lib = ModelLibrary::Default();
  EXPECT_TRUE(lib.Contains(1));
  EXPECT_TRUE(lib.Contains(17));
  EXPECT_TRUE(lib.Contains(101));
  EXPECT_TRUE(lib.Contains(302));
  EXPECT_EQ(lib.IdOf("stanford_bunny"), 302);
  // Every manifest's mesh is inside the checkout (nothing beside it is needed).
  const fs::path assets = fs::weakly_canonical(AssetsDir());
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(assets / "models")) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text.find("../"), std::string::npos) << e.path() << " points outside assets/models";
  }
}

TEST(ModelLibrary, AssetsDirHonoursEnvironment) {
  EXPECT_TRUE(fs::exists(AssetsDir())) << AssetsDir();
  ::setenv("TESTBED_ASSETS", "/tmp/some_assets", 1);
  EXPECT_EQ(AssetsDir(), fs::path("/tmp/some_assets"));
  ::unsetenv("TESTBED_ASSETS");
}

}  // namespace
}  // namespace testbed
