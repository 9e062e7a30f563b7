// The native PLY reader (models/ply_reader.cc) returns the mesh the assimp path returned
// for the same file (issue 19, item 12), on the files the testbed writes for its datasets
// (real models through SavePly, binary and ASCII, plain / coloured / textured) and on
// hand-made fixtures (quads, no normals, unused and duplicate vertices, big-endian, other
// integer and colour types); and the fuzzer's crash input is a one-line error. Likewise the
// native OBJ reader (models/obj_reader.cc, ObjReader.*): the same mesh as assimp's on the
// shipped OBJ models and on fixtures, one-line errors naming the line for bad files.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "models/model_io.h"
#include "models/model_io_internal.h"
#include "models/primitives.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

std::string ToText(const Eigen::Vector3f& v) {
  std::ostringstream o;
  o << v.transpose();
  return o.str();
}

// Exact for binary files; `tol` for ASCII ones (assimp's fast_atof is not always
// correctly rounded).
void ExpectSameMesh(const Mesh& a, const Mesh& b, float tol, const std::string& what) {
  ASSERT_EQ(a.positions.size(), b.positions.size()) << what;
  ASSERT_EQ(a.triangles.size(), b.triangles.size()) << what;
  ASSERT_EQ(a.uvs.size(), b.uvs.size()) << what;
  ASSERT_EQ(a.colors.size(), b.colors.size()) << what;
  ASSERT_EQ(a.normals.size(), b.normals.size()) << what;
  int bad = 0;
  for (std::size_t i = 0; i < a.positions.size() && bad < 5; ++i) {
    const bool same = (a.positions[i] - b.positions[i]).lpNorm<Eigen::Infinity>() <= tol &&
                      (a.normals[i] - b.normals[i]).lpNorm<Eigen::Infinity>() <= std::max(tol, 1e-6f) &&
                      (a.uvs.empty() || (a.uvs[i] - b.uvs[i]).lpNorm<Eigen::Infinity>() <= tol) &&
                      (a.colors.empty() || (a.colors[i] - b.colors[i]).lpNorm<Eigen::Infinity>() <= tol);
    if (!same) {
      ++bad;
      ADD_FAILURE() << what << ": vertex " << i << " native p " << a.positions[i].transpose() << " n "
                    << a.normals[i].transpose() << " / assimp p " << b.positions[i].transpose() << " n "
                    << b.normals[i].transpose()
                    << (a.colors.empty() ? std::string() : " c " + ToText(a.colors[i]) + " / " + ToText(b.colors[i]));
    }
  }
  for (std::size_t f = 0; f < a.triangles.size(); ++f) {
    if (a.triangles[f] != b.triangles[f]) {
      ADD_FAILURE() << what << ": triangle " << f << ": " << a.triangles[f].transpose() << " vs "
                    << b.triangles[f].transpose();
      break;
    }
  }
  EXPECT_EQ(a.face_material, b.face_material) << what;
  ASSERT_EQ(a.materials.size(), b.materials.size()) << what;
  for (std::size_t k = 0; k < a.materials.size(); ++k) {
    EXPECT_EQ(a.materials[k].name, b.materials[k].name) << what;
    EXPECT_EQ(a.materials[k].base_color, b.materials[k].base_color) << what;
    ASSERT_EQ(!a.materials[k].texture, !b.materials[k].texture) << what;
    if (a.materials[k].texture) EXPECT_EQ(a.materials[k].texture->rgb, b.materials[k].texture->rgb) << what;
  }
}

void CompareFile(const fs::path& f, float tol = 0.f) {
  const Mesh native = LoadMesh(f, 0.001);
  const Mesh assimp = models_internal::LoadWithAssimp(f, 0.001, /*assimp_join=*/true);
  ExpectSameMesh(native, assimp, tol * 0.001f, f.filename().string());
}

fs::path Real(const std::string& rel) { return fs::path(TESTBED_SOURCE_DIR) / "assets/models/real" / rel; }

TEST(PlyReader, MatchesAssimpOnDatasetModels) {
  const fs::path d = test::TempDir("ply_native_models");
  Mesh colored = MakeCylinder(0.03f, 0.1f, 24);
  colored.colors.assign(colored.positions.size(), Eigen::Vector3f(0.2f, 0.5f, 0.9f));
  for (std::size_t i = 0; i < colored.colors.size(); i += 3) colored.colors[i] = Eigen::Vector3f(1, 0, 0.25f);
  Mesh box = MakeBox(Eigen::Vector3f(0.1f, 0.05f, 0.02f));
  const std::array<Eigen::Vector4f, 6> rects = {
      Eigen::Vector4f(0, 0, .5f, .5f), Eigen::Vector4f(.5f, 0, 1, .5f), Eigen::Vector4f(0, .5f, .5f, 1),
      Eigen::Vector4f(.5f, .5f, 1, 1), Eigen::Vector4f(0, 0, 1, 1),     Eigen::Vector4f(0, 0, .25f, .25f)};
  Mesh textured = MakeBox(Eigen::Vector3f(0.1f, 0.05f, 0.02f), &rects);
  auto tex = std::make_shared<Texture>();
  tex->width = 4;
  tex->height = 2;
  for (int i = 0; i < 24; ++i) tex->rgb.push_back(static_cast<std::uint8_t>(i * 10));
  textured.materials[0].texture = tex;
  const std::vector<std::pair<std::string, Mesh>> meshes = {
      {"tless_19", LoadMesh(Real("tless/obj_19.stl"))},  // what generate writes for real models
      {"foam_brick", LoadMesh(Real("ycb/061_foam_brick/textured.obj"))},
      {"box", box},
      {"colored", colored},
      {"textured", textured}};
  for (const auto& [name, mesh] : meshes) {
    for (const bool binary : {true, false}) {
      const fs::path f = d / (name + (binary ? "_bin" : "_ascii")) / "m.ply";
      SavePly(mesh, f, 1000.0, binary);
      CompareFile(f, binary ? 0.f : 1e-4f);
    }
  }
  fs::remove_all(d);
}

// Hand-made files: quads (one concave), no normals, an unused vertex, duplicate and
// near-duplicate vertices (joined within assimp's epsilon),
// ushort / uint list types, float and ushort colours, s / t coordinates.
TEST(PlyReader, MatchesAssimpOnFixtures) {
  const fs::path d = test::TempDir("ply_native_fixtures");
  const std::string head = "ply\nformat ascii 1.0\n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"quads.ply", head + "element vertex 7\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 3\nproperty list uchar int vertex_indices\nend_header\n"
                           "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.2 0.2 0\n5 5 5\n0 0 1\n"
                           "4 0 1 2 3\n4 0 1 4 3\n3 0 1 6\n"},
      {"dups.ply", head + "element vertex 6\nproperty double x\nproperty double y\nproperty double z\n"
                          "property float nx\nproperty float ny\nproperty float nz\n"
                          "property ushort red\nproperty ushort green\nproperty ushort blue\n"
                          "element face 2\nproperty list ushort uint vertex_index\nend_header\n"
                          "0 0 0 0 0 1 65535 0 0\n1 0 0 0 0 1 0 65535 0\n0 1 0 0 0 1 0 0 65535\n"
                          "0 0 0 0 0 1 65535 0 0\n1 0 0 0 0 0.9999999 0 65535 0\n0 -1 0 0 0 1 9 9 9\n"
                          "3 0 1 2\n3 3 5 4\n"},
      {"st.ply", head + "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                        "property float s\nproperty float t\nproperty float red\nproperty float green\n"
                        "property float blue\nelement face 2\nproperty list uchar int vertex_indices\n"
                        "end_header\n0 0 0 0 0 1 0 0\n1 0 0 1 0 0 1 0\n1 1 0 1 1 0 0 1\n0 1 0 0 1 .5 .5 .5\n"
                        "3 0 1 2\n3 0 2 3\n"},
  };
  for (const auto& [name, text] : files) {
    std::ofstream(d / name, std::ios::binary) << text;
    CompareFile(d / name, 1e-6f);
  }
  // Big-endian binary of the quads file.
  std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                   "property float z\nelement face 1\nproperty list uchar short vertex_indices\nend_header\n";
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& p : v) {
    for (float c : p) {
      std::uint32_t u;
      std::memcpy(&u, &c, 4);
      for (int k = 3; k >= 0; --k) be.push_back(static_cast<char>((u >> (8 * k)) & 0xFF));
    }
  }
  be += std::string("\x04\x00\x00\x00\x01\x00\x02\x00\x03", 9);
  std::ofstream(d / "be.ply", std::ios::binary) << be;
  CompareFile(d / "be.ply");
  EXPECT_EQ(LoadMesh(d / "be.ply").triangles.size(), 2u);
  fs::remove_all(d);
}

// OBJ / STL through assimp (STL's reader; OBJ's reference): the exact hash join that replaced assimp's
// JoinIdenticalVertices gives the mesh assimp's join gave, on the real models shipped.
// TESTBED_ALL_REAL_MODELS=1 compares every shipped OBJ and STL model (about a minute).
TEST(PlyReader, AssimpMeshesJoinAsAssimpDid) {
  std::vector<std::string> models = {"stanford/bunny/stanford-bunny.obj", "ycb/061_foam_brick/textured.obj",
                                     "ycb/025_mug/textured.obj", "tless/obj_19.stl", "tless/obj_06.stl"};
  if (std::getenv("TESTBED_ALL_REAL_MODELS")) {
    models.clear();
    for (const auto& e : fs::recursive_directory_iterator(Real("")))
      if (e.path().extension() == ".obj" || e.path().extension() == ".stl")
        models.push_back(fs::relative(e.path(), Real("")).string());
  }
  for (const std::string& rel : models) {
    const Mesh ours = models_internal::LoadWithAssimp(Real(rel), 0.001);
    const Mesh theirs = models_internal::LoadWithAssimp(Real(rel), 0.001, /*assimp_join=*/true);
    ExpectSameMesh(ours, theirs, 0.f, rel);
  }
  std::printf("%zu models compared\n", models.size());
}

// The native OBJ reader (models/obj_reader.cc) against assimp's, before LoadMesh compacts
// materials: positions, normals, uvs, colours, triangles, face materials and materials alike.
void CompareObj(const fs::path& f, float tol = 0.f) {
  const Mesh native = models_internal::LoadObj(f, 0.001);
  const Mesh assimp = models_internal::LoadWithAssimp(f, 0.001, /*assimp_join=*/true);
  ExpectSameMesh(native, assimp, tol, f.filename().string());
  if (tol > 0.f) return;
  // Bit for bit (ExpectSameMesh allows 1e-6 on normals; -0 and +0 differ in a file's bytes).
  auto same_bytes = [](const auto& a, const auto& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0);
  };
  EXPECT_TRUE(same_bytes(native.positions, assimp.positions)) << f.filename();
  EXPECT_TRUE(same_bytes(native.normals, assimp.normals)) << f.filename();
  EXPECT_TRUE(same_bytes(native.uvs, assimp.uvs)) << f.filename();
  EXPECT_TRUE(same_bytes(native.colors, assimp.colors)) << f.filename();
}

// Every shipped OBJ model (TESTBED_ALL_REAL_MODELS=1; by default the bunny, without normals,
// and two YCB models with vt / vn and a map_Kd texture), bit for bit.
TEST(ObjReader, MatchesAssimpOnShippedModels) {
  std::vector<std::string> models = {"stanford/bunny/stanford-bunny.obj", "ycb/061_foam_brick/textured.obj",
                                     "ycb/025_mug/textured.obj"};
  if (std::getenv("TESTBED_ALL_REAL_MODELS")) {
    models.clear();
    for (const auto& e : fs::recursive_directory_iterator(Real("")))
      if (e.path().extension() == ".obj") models.push_back(fs::relative(e.path(), Real("")).string());
  }
  for (const std::string& rel : models) CompareObj(Real(rel));
  std::printf("%zu OBJ models compared\n", models.size());
}

// Hand-made files for the awkward cases: quads (one concave), negative indices, v//vn,
// v/vt, no normals, o / g / s lines (a re-entered object, a repeated group), usemtl runs
// (back to an earlier material, an unknown name), faces before any usemtl after mtllib,
// Kd and map_Kd (with an option), homogeneous and coloured v, a continued line, CRLF, a BOM,
// numbers assimp's fast_atof rounds its own way.
TEST(ObjReader, MatchesAssimpOnFixtures) {
  const fs::path d = test::TempDir("obj_native_fixtures");
  Texture tex;
  tex.width = 2;
  tex.height = 2;
  tex.rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 9, 9, 9};
  SaveTexture(tex, d / "t.png");
  std::ofstream(d / "lib.mtl") << "# lib\nnewmtl red\nKd 1 0 0\nKa 0 0 0\n\nnewmtl grey tex\nKd 0.8 0.8 0.8\n"
                                  "map_Kd -clamp on t.png\nnewmtl dark\nKd 0.2 0.3 0.4\nmap_Kd t.png \n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"quads.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.2 0.2 0\nv 5 5 5\nv 0 0 1\n"
                    "f 1 2 3 4\nf 1 2 5 4\nf 1 2 7\nf -7 -6 -1\n"},
      {"normals.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 0 0.6 0.8\n"
                      "f 1//1 2//1 3//2\nf 2//1 4//1 3//2\nf -3//-1 -2//-1 -1//-2\n"},
      {"uv.obj", "v 0 0 0\r\nv 1.2345678 0 0\r\nv 0 1,5 0\r\nv 1e-3 1E+1 -0\r\nvt 0 0\r\nvt 1 0 0.5\r\n"
                 "vt 0.33333334 0.1\r\nf 1/1 2/2 3/3\r\nf 2/1 4/2 3/3\r\n"},
      {"continued.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 \\\n3\n"},
      {"groups.obj", "mtllib lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 2 1 1 2\n"
                     "f 1 2 3\no first\ns 1\nusemtl red\nf 2 4 3\ng part one\nusemtl grey tex\nf 1 2 5\n"
                     "usemtl red\nf 1 5 3\ns off\no second\nusemtl nowhere\nf 2 4 5\no first\nf 3 4 5\n"
                     "g part one\nf 1 3 6\ng other\nusemtl dark\nf 4 5 6\n"},
      {"colors.obj", "v 0 0 0 0 0 0\nv 1 0 0 0.5 0.25 1\nv 0 1 0 2 -1 0\nv 1 1 0 1 1 1\n"
                     "f 1 2 3\nf 2 4 3\n"},
  };
  for (const auto& [name, text] : files) {
    std::ofstream(d / name, std::ios::binary) << text;
    CompareObj(d / name);
  }
  // A UTF-8 byte order mark is skipped (assimp 5.2 dropped the line it starts).
  std::ofstream(d / "bom.obj", std::ios::binary) << "\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  EXPECT_EQ(LoadMesh(d / "bom.obj").positions.size(), 3u);
  fs::remove_all(d);
}

// What SaveObj writes: two materials (one textured), colours on every v, vt and vn.
TEST(ObjReader, MatchesAssimpOnWhatSaveObjWrites) {
  const fs::path d = test::TempDir("obj_native_saved");
  Texture tex;
  tex.width = 2;
  tex.height = 1;
  tex.rgb = {255, 0, 0, 9, 9, 9};
  Mesh box = MakeBox(Eigen::Vector3f(0.1f, 0.05f, 0.02f));
  box.colors.assign(box.positions.size(), Eigen::Vector3f(0.2f, 0.5f, 0.9f));
  box.materials.push_back(box.materials[0]);
  box.materials[1].name = "second";
  box.materials[1].base_color = Eigen::Vector3f(0.3f, 0.6f, 0.1f);
  box.materials[0].texture = std::make_shared<Texture>(tex);
  box.uvs.assign(box.positions.size(), Eigen::Vector2f(0.25f, 0.75f));
  box.face_material.assign(box.triangles.size(), 0);
  for (std::size_t f = 0; f < box.face_material.size(); f += 3) box.face_material[f] = 1;
  SaveObj(box, d / "saved.obj");
  CompareObj(d / "saved.obj");
  fs::remove_all(d);
}

// A file of many tiny meshes (40000 objects, each its own material run, no normals) costs
// what its lines cost: no per-mesh work over all vertices or objects.
TEST(ObjReader, ManySmallMeshesLoadInLinearTime) {
  const fs::path d = test::TempDir("obj_native_many");
  const int n = 40000;
  std::string text;
  for (int i = 0; i < n; ++i) text += "v " + std::to_string(i) + " 0 0\nv " + std::to_string(i) + " 1 0\nv " + std::to_string(i) + " 0 1\n";
  for (int i = 0; i < n; ++i) {
    text += "o part" + std::to_string(i) + "\nusemtl m" + std::to_string(i % 2) + "\nf " + std::to_string(3 * i + 1) + " " +
            std::to_string(3 * i + 2) + " " + std::to_string(3 * i + 3) + "\n";
  }
  std::ofstream(d / "many.obj") << text;
  const auto t0 = std::chrono::steady_clock::now();
  const Mesh m = LoadMesh(d / "many.obj");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(m.triangles.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(m.materials.size(), 2u);
  EXPECT_LT(s, 3.0);
  std::printf("%d meshes in %.3f s\n", n, s);
  fs::remove_all(d);
}

// What the native reader refuses, each as one line naming the file and line.
TEST(ObjReader, RefusesBadFilesWithTheirLine) {
  const fs::path d = test::TempDir("obj_native_bad");
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {tri + "f 1 2 4\n", "OBJ line 4: v index 4 above the 3 in the file"},
      {tri + "f 1 2 0\n", "OBJ line 4: face: index 0"},
      {tri + "f 1 2 -4\n", "OBJ line 4: face: v index -4 before the first v"},
      {tri + "vn 0 0 1\nf 1//1 2//2 3//1\n", "OBJ line 5: vn index 2 above the 1 in the file"},
      {tri + "f 1 2\n", "OBJ line 4: a face of 2 corners"},
      {"v 0 0 nan\n" + tri, "OBJ line 1: v: 'nan' is not a finite number"},
      {"v 0 0 1e39\n" + tri, "OBJ line 1: v: '1e39' is not a finite number"},
      {"v 0 0 0 1 2\n", "OBJ line 1: v needs 3, 4 or 6 numbers, got 5"},
      {tri + "vt 0\n", "OBJ line 4: vt needs 2 or 3 numbers, got 1"},
      {tri + "f 1 2 3x\n", "OBJ line 4: face: '3x' is not an index"},
      {tri + "f 1/1/1/1 2 3\n", "OBJ line 4: face: '1/1/1/1' has more than 3 indices"},
      {tri + "vt 0 0\nf 1/1 2/1 3\n", "OBJ line 5: face: some corners have texture"},
      {"v 0 0 0\nv 1\f0 0\n", "OBJ line 2: control character 0x0C"},
      {tri, "mesh has no triangles"},
      {"v 0 0 0 1 1 1\nv 0 1 0\n", "OBJ line 2: v lines with and without colours"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path f = d / ("bad" + std::to_string(i) + ".obj");
    std::ofstream(f, std::ios::binary) << cases[i].first;
    try {
      LoadMesh(f);
      ADD_FAILURE() << "loaded case " << i;
    } catch (const std::runtime_error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(f.filename().string() + ": " + cases[i].second), std::string::npos) << i << ": " << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  }
  fs::remove_all(d);
}

// The fuzzer's input that segfaulted assimp (FuzzReaders.Ply past 5000 inputs): a form
// feed between a property's type and name in a binary file's header.
TEST(PlyReader, FuzzCrashInputIsOneLineError) {
  const fs::path f = fs::path(TESTBED_SOURCE_DIR) / "tests/models/data/fuzz_ply_crash.ply";
  ASSERT_TRUE(fs::exists(f));
  try {
    LoadMesh(f);
    FAIL() << "loaded";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("fuzz_ply_crash.ply: PLY header line 9: control character 0x0C"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
}

// Timing helper, skipped unless asked (no big file is committed). Write a 2M-triangle
// sphere (1M vertices with normals and colours, as SavePly writes dataset models) with
//   TESTBED_LARGE_MESH_WRITE=/tmp/big.ply tests/ply_reader_test --gtest_filter=*LargeMesh*
// (or big.obj), then time one load with
//   /usr/bin/time -v env TESTBED_LARGE_MESH_READ=/tmp/big.ply tests/ply_reader_test --gtest_filter=*LargeMesh*
// (TESTBED_LARGE_MESH_ASSIMP=1 reads it through assimp, =2 with assimp's own vertex join).
TEST(PlyReader, LargeMeshTiming) {
  const char* w = std::getenv("TESTBED_LARGE_MESH_WRITE");
  const char* r = std::getenv("TESTBED_LARGE_MESH_READ");
  if (!w && !r) GTEST_SKIP() << "set TESTBED_LARGE_MESH_WRITE or TESTBED_LARGE_MESH_READ";
  if (w) {
    const int n = 1000;  // n x (n + 1) grid on a sphere: 2 n^2 triangles
    Mesh m;
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j < n; ++j) {
        const float th = static_cast<float>(M_PI) * (0.001f + 0.998f * i / n), ph = 2.f * static_cast<float>(M_PI) * j / n;
        const Eigen::Vector3f d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
        m.positions.push_back(0.05f * d);
        m.normals.push_back(d);
        m.colors.push_back(Eigen::Vector3f(0.5f + 0.5f * d.x(), 0.5f, 0.5f + 0.5f * d.z()));
      }
    }
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const int a = i * n + j, b = i * n + (j + 1) % n, c = a + n, e = b + n;
        m.triangles.emplace_back(a, c, b);
        m.triangles.emplace_back(b, c, e);
      }
    }
    m.materials.push_back(Material{});
    if (fs::path(w).extension() == ".obj") SaveObj(m, w);
    else SavePly(m, w, 1000.0, true);
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const Mesh m = std::getenv("TESTBED_LARGE_MESH_ASSIMP") ? models_internal::LoadWithAssimp(r, 0.001, std::getenv("TESTBED_LARGE_MESH_ASSIMP")[0] == '2')
                                                          : LoadMesh(r, 0.001);
  std::printf("%s: %zu vertices, %zu triangles in %.2f s\n", r, m.positions.size(), m.triangles.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  EXPECT_GT(m.triangles.size(), 0u);
}

}  // namespace
}  // namespace testbed
