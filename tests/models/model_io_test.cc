// Round trips through the writers and readers (OBJ, glTF, GLB, PLY) and error messages.
#include <gtest/gtest.h>

#include <filesystem>
#include <chrono>
#include <fstream>

#include "models/model_io.h"
#include "models/model_library.h"
#include "models/procedural.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace testbed {
namespace {
namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;

const std::vector<Model>& Models() {
  static const std::vector<Model> models = BuiltinModels();
  return models;
}

void ExpectSameGeometry(const Mesh& a, const Mesh& b, double tol) {
  EXPECT_EQ(a.NumTriangles(), b.NumTriangles());
  const Eigen::AlignedBox3f ba = a.BoundingBox(), bb = b.BoundingBox();
  EXPECT_LT((ba.min() - bb.min()).cwiseAbs().maxCoeff(), tol);
  EXPECT_LT((ba.max() - bb.max()).cwiseAbs().maxCoeff(), tol);
  double area_a = 0, area_b = 0;
  for (const auto& t : a.triangles)
    area_a += 0.5 * (a.positions[t[1]] - a.positions[t[0]]).cross(a.positions[t[2]] - a.positions[t[0]]).norm();
  for (const auto& t : b.triangles)
    area_b += 0.5 * (b.positions[t[1]] - b.positions[t[0]]).cross(b.positions[t[2]] - b.positions[t[0]]).norm();
  EXPECT_NEAR(area_a, area_b, 1e-4 * area_a);
}

// Mean texture colour seen through the UVs at the triangle centroids.
Eigen::Vector3f MeanSurfaceColor(const Mesh& m) {
  Eigen::Vector3f s = Eigen::Vector3f::Zero();
  for (std::size_t f = 0; f < m.triangles.size(); ++f) {
    const auto& t = m.triangles[f];
    const Material& mat = m.materials[m.MaterialOf(f)];
    Eigen::Vector3f c = mat.base_color;
    if (mat.texture && !m.uvs.empty()) {
      const Eigen::Vector2f uv = (m.uvs[t[0]] + m.uvs[t[1]] + m.uvs[t[2]]) / 3.f;
      c = c.cwiseProduct(mat.texture->Sample(uv.x(), uv.y()));
    }
    s += c;
  }
  return s / static_cast<float>(m.triangles.size());
}

class RoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(RoundTrip, EveryBuiltinModelKeepsGeometryAndLook) {
  const std::string ext = GetParam();
  const fs::path dir = TempDir(ext.substr(1));
  for (const Model& m : Models()) {
    SCOPED_TRACE(m.name + ext);
    const fs::path file = dir / (m.name + ext);
    Mesh back;
    if (ext == ".ply") {
      SavePly(m.mesh, file);  // millimetres
      back = LoadMesh(file, 0.001);
    } else if (ext == ".ply_ascii") {
      const fs::path f2 = dir / (m.name + ".ply");
      SavePly(m.mesh, f2, 1.0, /*binary=*/false);
      back = LoadMesh(f2, 1.0);
    } else if (ext == ".obj") {
      SaveObj(m.mesh, file);
      back = LoadMesh(file);
    } else {
      SaveGltf(m.mesh, file);
      back = LoadMesh(file);
    }
    std::string err;
    ASSERT_TRUE(back.IsValid(&err)) << err;
    ExpectSameGeometry(m.mesh, back, 1e-5);
    EXPECT_EQ(back.uvs.empty(), m.mesh.uvs.empty());
    // Texture and colours survive (PLY bakes material colours into vertex colours).
    const Eigen::Vector3f ca = MeanSurfaceColor(m.mesh);
    Eigen::Vector3f cb = MeanSurfaceColor(back);
    if (!back.colors.empty() && back.uvs.empty()) {
      cb.setZero();
      for (const auto& t : back.triangles) cb += back.colors[t[0]];
      cb /= static_cast<float>(back.triangles.size());
    }
    EXPECT_LT((ca - cb).cwiseAbs().maxCoeff(), 0.02f) << ca.transpose() << " vs " << cb.transpose();
    if (m.textured) {
      ASSERT_TRUE(back.materials[0].texture);
      EXPECT_EQ(back.materials[0].texture->width, m.mesh.materials[0].texture->width);
      EXPECT_TRUE(back.materials[0].texture->rgb == m.mesh.materials[0].texture->rgb);  // PNG is lossless
    }
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Formats, RoundTrip, ::testing::Values(".obj", ".gltf", ".glb", ".ply", ".ply_ascii"),
                         [](const auto& info) { return info.param.substr(1); });

TEST(ModelIo, PlyHeaderIsBopCompatible) {
  const fs::path dir = TempDir("plyheader");
  SavePly(Models()[0].mesh, dir / "obj_000001.ply");
  std::ifstream in(dir / "obj_000001.ply", std::ios::binary);
  std::string header, line;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  EXPECT_NE(header.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(header.find("comment TextureFile obj_000001.png"), std::string::npos);
  EXPECT_NE(header.find("property float nx"), std::string::npos);
  EXPECT_NE(header.find("property float texture_u"), std::string::npos);
  EXPECT_NE(header.find("property list uchar int vertex_indices"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir / "obj_000001.png"));
  // Untextured: vertex colours, no texture line; positions in mm.
  SavePly(Models()[11].mesh, dir / "obj_000012.ply", 1000.0, false);
  std::ifstream in2(dir / "obj_000012.ply");
  header.clear();
  while (std::getline(in2, line) && line != "end_header") header += line + "\n";
  EXPECT_EQ(header.find("TextureFile"), std::string::npos);
  EXPECT_NE(header.find("property uchar red"), std::string::npos);
  std::getline(in2, line);
  std::istringstream ss(line);
  double x, y, z;
  ss >> x >> y >> z;
  EXPECT_NEAR(std::abs(x), 40.0, 1e-3);  // block is 80 mm long
  fs::remove_all(dir);
}

TEST(ModelIo, ErrorsNameTheFile) {
  try {
    LoadMesh("/nonexistent/thing.obj");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/thing.obj"), std::string::npos);
  }
  const fs::path dir = TempDir("errors");
  {
    std::ofstream(dir / "broken.gltf") << "{ not json";
    std::ofstream(dir / "broken.obj") << "this is not an obj\n";
    std::ofstream(dir / "missing_tex.obj") << "mtllib missing_tex.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n";
    std::ofstream(dir / "missing_tex.mtl") << "newmtl a\nKd 1 1 1\nmap_Kd nothere.png\n";
  }
  for (const char* f : {"broken.gltf", "broken.obj", "missing_tex.obj"}) {
    try {
      LoadMesh(dir / f);
      FAIL() << f;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(LoadTexture(dir / "broken.obj"), std::runtime_error);
  EXPECT_THROW(SaveGltf(Models()[0].mesh, dir / "x.fbx"), std::runtime_error);
  fs::remove_all(dir);
}

TEST(ModelIo, StlThroughAssimpGetsSmoothNormalsAndScale) {
  const fs::path dir = TempDir("stl");
  // A unit tetrahedron in mm, ASCII STL with zero normals.
  {
    std::ofstream s(dir / "t.stl");
    s << "solid t\n";
    const double v[4][3] = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {0, 0, 10}};
    const int f[4][3] = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    for (const auto& t : f) {
      s << "facet normal 0 0 0\nouter loop\n";
      for (int k : t) s << "vertex " << v[k][0] << ' ' << v[k][1] << ' ' << v[k][2] << "\n";
      s << "endloop\nendfacet\n";
    }
    s << "endsolid t\n";
  }
  const Mesh m = LoadMesh(dir / "t.stl", 0.001);
  EXPECT_EQ(m.NumTriangles(), 4u);
  EXPECT_NEAR(m.BoundingBox().sizes().x(), 0.01f, 1e-7);
  for (const auto& n : m.normals) EXPECT_NEAR(n.norm(), 1.f, 1e-5);
  // Outward: the normal at each vertex points away from the centroid.
  const Eigen::Vector3f c(0.0025f, 0.0025f, 0.0025f);
  for (std::size_t i = 0; i < m.positions.size(); ++i) EXPECT_GT(m.normals[i].dot(m.positions[i] - c), 0.f);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace testbed

namespace testbed {
namespace {

std::string GltfError(const std::filesystem::path& f) {
  try {
    LoadMesh(f);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// The fuzzer's glTF input 4225 (an index accessor of count 4294967296 over a 144-byte
// view) took 31.7 s allocating 16 GB; sizes now come from the file's own declarations,
// checked before any allocation. Node graphs that are not trees are refused too.
TEST(ModelIo, GltfDeclaredSizesAreCheckedFirst) {
  namespace fs = std::filesystem;
  const fs::path fixture = fs::path(TESTBED_SOURCE_DIR) / "tests/models/data/fuzz_gltf_slow.gltf";
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = GltfError(fixture);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  EXPECT_NE(e.find("fuzz_gltf_slow.gltf: "), std::string::npos) << e;
  EXPECT_NE(e.find("accessor count 4294967296 outside 1..200000000"), std::string::npos) << e;
  const std::string text = test::ReadFile(fixture);
  const fs::path d = test::TempDir("gltf_sizes");
  auto variant = [&](const std::string& from, const std::string& to, bool repaired = false) {
    std::string t = text;
    if (repaired) t.replace(t.find("4294967296"), 10, "36");
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    t.replace(at, from.size(), to);
    const fs::path f = d / "v.gltf";
    std::ofstream(f, std::ios::binary) << t;
    return GltfError(f);
  };
  EXPECT_EQ(variant("4294967296", "36"), "");  // the repaired file loads
  EXPECT_NE(variant("4294967296", "37").find("reads past the end of bufferView 2 (144 bytes)"), std::string::npos);
  const std::string outside = variant("\"byteOffset\": 576", "\"byteOffset\": 700", true);
  EXPECT_NE(outside.find("lies outside buffer 0 of 720 bytes"), std::string::npos) << outside;
  const std::string cycle = variant("\"mesh\": 0\n", "\"mesh\": 0, \"children\": [0]\n", true);
  EXPECT_NE(cycle.find("node 0 is reached twice"), std::string::npos) << cycle;
  std::filesystem::remove_all(d);
}

}  // namespace
}  // namespace testbed
