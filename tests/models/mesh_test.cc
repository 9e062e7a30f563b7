// Mesh operations and texture sampling.
#include <gtest/gtest.h>

#include "models/mesh.h"
#include "models/procedural.h"
#include "core/random.h"

namespace testbed {
namespace {

Mesh Tetra() {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  m.materials.push_back(Material{});
  m.ComputeVertexNormals();
  return m;
}

TEST(Mesh, VertexNormalsPointOutwardAndAreUnit) {
  const Mesh m = Tetra();
  const Eigen::Vector3f centroid(0.25f, 0.25f, 0.25f);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    EXPECT_NEAR(m.normals[i].norm(), 1.f, 1e-6);
    EXPECT_GT(m.normals[i].dot(m.positions[i] - centroid), 0.f);
  }
  // Vertex 0 touches three axis-aligned faces of equal area: normal is -(1,1,1)/sqrt(3).
  EXPECT_TRUE(m.normals[0].isApprox(-Eigen::Vector3f::Ones().normalized(), 1e-5f));
}

TEST(Mesh, BoundingBoxAndScale) {
  Mesh m = MakeBox(Eigen::Vector3f(0.2f, 0.4f, 0.6f));
  Eigen::AlignedBox3f b = m.BoundingBox();
  EXPECT_TRUE(b.sizes().isApprox(Eigen::Vector3f(0.2f, 0.4f, 0.6f)));
  m.Scale(0.001f);
  b = m.BoundingBox();
  EXPECT_TRUE(b.sizes().isApprox(Eigen::Vector3f(0.2e-3f, 0.4e-3f, 0.6e-3f)));
  EXPECT_TRUE(Mesh().BoundingBox().isEmpty());
}

TEST(Mesh, AppendTransformsAndShiftsIndicesAndMaterials) {
  RandomStream rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    Mesh a = MakeBox(Eigen::Vector3f(1, 1, 1));
    SetSingleColor(&a, Eigen::Vector3f(1, 0, 0));
    Mesh b = Tetra();
    SetSingleColor(&b, Eigen::Vector3f(0, 1, 0));
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.linear() = Eigen::Quaternionf(static_cast<float>(rng.Normal()), static_cast<float>(rng.Normal()),
                                    static_cast<float>(rng.Normal()), static_cast<float>(rng.Normal()))
                     .normalized()
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3f(static_cast<float>(rng.Normal()), static_cast<float>(rng.Normal()), 0.5f);
    const std::size_t na = a.positions.size(), fa = a.triangles.size();
    a.Append(b, T);
    std::string err;
    ASSERT_TRUE(a.IsValid(&err)) << err;
    ASSERT_EQ(a.positions.size(), na + b.positions.size());
    ASSERT_EQ(a.materials.size(), 2u);
    for (std::size_t i = 0; i < b.positions.size(); ++i) {
      EXPECT_TRUE(a.positions[na + i].isApprox(T * b.positions[i], 1e-5f));
      EXPECT_TRUE(a.normals[na + i].isApprox(T.linear() * b.normals[i], 1e-5f));
    }
    for (std::size_t f = 0; f < b.triangles.size(); ++f) {
      EXPECT_EQ(a.triangles[fa + f], b.triangles[f] + Eigen::Vector3i::Constant(static_cast<int>(na)));
      EXPECT_EQ(a.MaterialOf(fa + f), 1);
    }
    EXPECT_EQ(a.MaterialOf(0), 0);
    EXPECT_TRUE(a.materials[1].base_color.isApprox(Eigen::Vector3f(0, 1, 0)));
  }
}

TEST(Mesh, AppendIntoEmptyKeepsMaterials) {
  Mesh empty;
  Mesh b = Tetra();
  SetSingleColor(&b, Eigen::Vector3f(0, 0, 1));
  empty.Append(b);
  EXPECT_EQ(empty.materials.size(), 1u);
  EXPECT_TRUE(empty.face_material.empty());
  std::string err;
  EXPECT_TRUE(empty.IsValid(&err)) << err;
}

TEST(Mesh, AppendFillsMissingUvs) {
  std::array<Eigen::Vector4f, 6> rects;
  rects.fill(Eigen::Vector4f(0, 0, 1, 1));
  Mesh a = MakeBox(Eigen::Vector3f(1, 1, 1), &rects);
  a.Append(Tetra());
  EXPECT_EQ(a.uvs.size(), a.positions.size());
}

TEST(Mesh, IsValidReportsProblems) {
  std::string err;
  Mesh m = Tetra();
  EXPECT_TRUE(m.IsValid(&err));
  m.triangles.push_back({0, 1, 7});
  EXPECT_FALSE(m.IsValid(&err));
  EXPECT_NE(err.find("out of range"), std::string::npos) << err;
  m = Tetra();
  m.normals.pop_back();
  EXPECT_FALSE(m.IsValid(&err));
  EXPECT_NE(err.find("normals"), std::string::npos) << err;
  m = Tetra();
  m.materials.clear();
  EXPECT_FALSE(m.IsValid(&err));
  m = Tetra();
  m.face_material = {0, 0, 0, 3};
  EXPECT_FALSE(m.IsValid(&err));
  EXPECT_NE(err.find("face_material"), std::string::npos) << err;
  m = Tetra();
  m.uvs.resize(2);
  EXPECT_FALSE(m.IsValid(&err));
  m = Tetra();
  m.positions[2].x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(m.IsValid(&err));
}

Texture Grid2x2() {
  // Row 0 (top): red, green; row 1: blue, white.
  Texture t;
  t.width = 2;
  t.height = 2;
  t.rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255};
  return t;
}

TEST(Texture, SampleAtTexelCentresIsExactWithVUp) {
  const Texture t = Grid2x2();
  EXPECT_TRUE(t.Sample(0.25f, 0.75f).isApprox(Eigen::Vector3f(1, 0, 0)));  // top-left
  EXPECT_TRUE(t.Sample(0.75f, 0.75f).isApprox(Eigen::Vector3f(0, 1, 0)));  // top-right
  EXPECT_TRUE(t.Sample(0.25f, 0.25f).isApprox(Eigen::Vector3f(0, 0, 1)));  // bottom-left
  EXPECT_TRUE(t.Sample(0.75f, 0.25f).isApprox(Eigen::Vector3f(1, 1, 1)));
}

TEST(Texture, BilinearMidpointAndWrap) {
  const Texture t = Grid2x2();
  // Midway between the top texels.
  EXPECT_TRUE(t.Sample(0.5f, 0.75f).isApprox(Eigen::Vector3f(0.5f, 0.5f, 0)));
  // u = 0 lies between the left texel and (wrapped) right texel.
  EXPECT_TRUE(t.Sample(0.0f, 0.75f).isApprox(Eigen::Vector3f(0.5f, 0.5f, 0)));
  // Periodicity over random samples.
  RandomStream rng(3);
  const Texture w = ProceduralTexture("noise", 16, 9);
  for (int i = 0; i < 200; ++i) {
    const float u = static_cast<float>(rng.Uniform(-2, 2)), v = static_cast<float>(rng.Uniform(-2, 2));
    const int ku = rng.UniformInt(-3, 3), kv = rng.UniformInt(-3, 3);
    EXPECT_TRUE(w.Sample(u, v).isApprox(w.Sample(u + ku, v + kv), 1e-3f)) << u << " " << v;
    const Eigen::Vector3f c = w.Sample(u, v);
    EXPECT_GE(c.minCoeff(), 0.f);
    EXPECT_LE(c.maxCoeff(), 1.f);
  }
}

TEST(Texture, EmptySamplesWhite) {
  EXPECT_TRUE(Texture().Sample(0.3f, 0.3f).isApprox(Eigen::Vector3f(1, 1, 1)));
}

}  // namespace
}  // namespace testbed
