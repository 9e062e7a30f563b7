// Built-in procedural models: valid, deterministic, sensible, feature-rich where textured.
#include <gtest/gtest.h>

#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "models/model_library.h"
#include "models/procedural.h"
#include "core/random.h"
#include <map>

namespace testbed {
namespace {

const std::vector<Model>& Models() {
  static const std::vector<Model> models = BuiltinModels();
  return models;
}

// Ids 1-17, paper 002's shape catalogue 18-49 (models/shape_catalogue.h), then paper
// 004's nine shop-floor items 50-58 (models/sharework_items.h).
TEST(Procedural, IdsOneToSeventeenThenTheShopFloorItemsUniqueNamesValidMeshes) {
  const auto& models = Models();
  ASSERT_EQ(models.size(), 58u);
  std::set<std::string> names;
  for (std::size_t i = 0; i < models.size(); ++i) {
    const Model& m = models[i];
    SCOPED_TRACE(m.name);
    EXPECT_EQ(m.id, static_cast<int>(i) + 1);
    EXPECT_TRUE(names.insert(m.name).second);
    std::string err;
    EXPECT_TRUE(m.mesh.IsValid(&err)) << err;
    EXPECT_GT(m.mesh.NumTriangles(), 10u);
    EXPECT_EQ(m.source, "builtin");
  }
  for (const char* n : {"screwdriver", "e_driver", "pliers", "wrench", "stapler", "block", "box",
                        "wooden_plank", "disc_with_holes", "bracket", "tea_box_peach"}) {
    EXPECT_TRUE(names.count(n)) << n;
  }
}

TEST(Procedural, RestOnGroundCentredWithSensibleSizes) {
  for (const Model& m : Models()) {
    SCOPED_TRACE(m.name);
    const Eigen::AlignedBox3f box = m.mesh.BoundingBox();
    EXPECT_NEAR(box.min().z(), 0.f, 1e-6);
    EXPECT_NEAR(box.center().x(), 0.f, 1e-5);
    EXPECT_NEAR(box.center().y(), 0.f, 1e-5);
    EXPECT_GT(m.info.diameter, 0.05);
    // Table-top objects; paper 004's bar and tongs are real-sized shop-floor items.
    EXPECT_LT(m.info.diameter, m.id >= 50 ? 1.2 : 0.45);
    EXPECT_NEAR(m.info.min.z(), 0.0, 1e-6);
    EXPECT_NEAR(m.info.size.x(), box.sizes().x(), 1e-6);
  }
  const auto& models = Models();
  for (int i = 0; i < 4; ++i) {  // grocery boxes ~0.06 - 0.25 m
    EXPECT_TRUE(models[i].textured);
    EXPECT_GE(models[i].info.size.minCoeff(), 0.05);
    EXPECT_LE(models[i].info.size.maxCoeff(), 0.26);
    EXPECT_TRUE(models[i].info.symmetries_discrete.empty());
    EXPECT_TRUE(models[i].info.symmetries_continuous.empty());
  }
  for (int i = 4; i < 6; ++i) {  // cans 0.066 x 0.12
    EXPECT_NEAR(models[i].info.size.x(), 0.066, 1e-3);
    EXPECT_NEAR(models[i].info.size.z(), 0.12, 1e-3);
    ASSERT_EQ(models[i].info.symmetries_continuous.size(), 1u);
    EXPECT_NEAR(models[i].info.symmetries_continuous[0].axis.z(), 1.0, 1e-12);
  }
  for (int i = 6; i < 16; ++i) EXPECT_FALSE(models[i].textured) << models[i].name;
  EXPECT_TRUE(models[16].textured);  // the look-alike box
}

// 17 is the tea box (3) with a flavour band: same geometry, UVs and atlas size; most of
// the label identical, a small but real part different; the difference a band across the
// front face.
TEST(Procedural, LookAlikeSharesMostOfTheTeaBoxLabel) {
  const Model& tea = Models()[2];
  const Model& peach = Models()[16];
  EXPECT_EQ(tea.name, "tea_box");
  EXPECT_EQ(peach.name, "tea_box_peach");
  EXPECT_EQ(peach.category, "box");
  EXPECT_EQ(0, std::memcmp(tea.mesh.positions.data(), peach.mesh.positions.data(),
                           tea.mesh.positions.size() * sizeof(Eigen::Vector3f)));
  ASSERT_EQ(tea.mesh.uvs.size(), peach.mesh.uvs.size());
  EXPECT_EQ(0, std::memcmp(tea.mesh.uvs.data(), peach.mesh.uvs.data(),
                           tea.mesh.uvs.size() * sizeof(Eigen::Vector2f)));
  EXPECT_EQ(tea.info.diameter, peach.info.diameter);
  EXPECT_TRUE(peach.info.symmetries_discrete.empty());
  const Texture& a = *tea.mesh.materials[0].texture;
  const Texture& b = *peach.mesh.materials[0].texture;
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  std::size_t differ = 0;
  std::vector<int> rows(a.height, 0);
  for (int y = 0; y < a.height; ++y) {
    for (int x = 0; x < a.width; ++x) {
      const std::size_t i = (static_cast<std::size_t>(y) * a.width + x) * 3;
      if (a.rgb[i] != b.rgb[i] || a.rgb[i + 1] != b.rgb[i + 1] || a.rgb[i + 2] != b.rgb[i + 2]) {
        ++differ;
        if (x < 1024) ++rows[y];  // front face columns
      }
    }
  }
  const double fraction = double(differ) / (double(a.width) * a.height);
  std::cout << "tea_box_peach: " << 100 * fraction << " % of the label atlas differs from tea_box\n";
  EXPECT_GT(fraction, 0.03);
  EXPECT_LT(fraction, 0.2);
  // The front face is the atlas' first W x H block (W = 1024 for the tea box): its band
  // rows (58-73 % of H) differ across most of the face width, its top rows do not.
  const int face_h = static_cast<int>(std::lround(1024.0 * 0.13 / 0.17));
  const int band_row = static_cast<int>(0.65 * face_h);
  EXPECT_GT(rows[band_row], 1024 * 6 / 10);
  int top_rows_differing = 0;
  for (int y = 0; y < static_cast<int>(0.1 * face_h); ++y) top_rows_differing += rows[y] > 0;
  EXPECT_EQ(top_rows_differing, 0);
}

TEST(Procedural, OutwardNormalsAndWinding) {
  // Face normals from winding agree with stored vertex normals on most faces (flat parts).
  for (const Model& m : Models()) {
    SCOPED_TRACE(m.name);
    std::size_t agree = 0, total = 0;
    for (const auto& t : m.mesh.triangles) {
      const Eigen::Vector3f& a = m.mesh.positions[t[0]];
      const Eigen::Vector3f n = (m.mesh.positions[t[1]] - a).cross(m.mesh.positions[t[2]] - a);
      if (n.norm() < 1e-12f) continue;
      ++total;
      const Eigen::Vector3f vn = m.mesh.normals[t[0]] + m.mesh.normals[t[1]] + m.mesh.normals[t[2]];
      agree += n.dot(vn) > 0;
    }
    EXPECT_EQ(agree, total);
  }
}

TEST(Procedural, DeclaredSymmetriesMapTheMeshOntoItself) {
  for (const Model& m : Models()) {
    SCOPED_TRACE(m.name);
    for (const Eigen::Isometry3d& s : m.info.symmetries_discrete) {
      EXPECT_NEAR(s.linear().determinant(), 1.0, 1e-9);
      double worst = 0;
      for (const auto& p : m.mesh.positions) {
        const Eigen::Vector3d q = s * p.cast<double>();
        double best = 1e9;
        for (const auto& r : m.mesh.positions) best = std::min(best, (r.cast<double>() - q).norm());
        worst = std::max(worst, best);
      }
      EXPECT_LT(worst, 1e-5);
    }
  }
}

TEST(Procedural, DeterministicByteIdentical) {
  const std::vector<Model> a = BuiltinModels();
  const std::vector<Model> b = BuiltinModels();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(a[i].name);
    ASSERT_EQ(a[i].mesh.positions.size(), b[i].mesh.positions.size());
    EXPECT_EQ(0, std::memcmp(a[i].mesh.positions.data(), b[i].mesh.positions.data(),
                             a[i].mesh.positions.size() * sizeof(Eigen::Vector3f)));
    EXPECT_EQ(0, std::memcmp(a[i].mesh.uvs.data(), b[i].mesh.uvs.data(),
                             a[i].mesh.uvs.size() * sizeof(Eigen::Vector2f)));
    EXPECT_EQ(a[i].mesh.triangles, b[i].mesh.triangles);
    ASSERT_EQ(a[i].mesh.materials.size(), b[i].mesh.materials.size());
    for (std::size_t k = 0; k < a[i].mesh.materials.size(); ++k) {
      const auto& ta = a[i].mesh.materials[k].texture;
      const auto& tb = b[i].mesh.materials[k].texture;
      ASSERT_EQ(static_cast<bool>(ta), static_cast<bool>(tb));
      if (ta) {
        EXPECT_TRUE(ta->rgb == tb->rgb);
      }
    }
    EXPECT_EQ(a[i].info.diameter, b[i].info.diameter);
  }
}

// The front (-y) face of a grocery box as a camera with fx = 525 sees it at 1 m: the face
// texture resampled through the mesh UVs to its 1 m image size, pasted into a grey 640x480
// frame.
cv::Mat FrontFaceAtOneMetre(const Model& m, int* face_w, int* face_h) {
  const Mesh& mesh = m.mesh;
  // The 4 vertices with normal -y.
  Eigen::Vector2f uv_lo(1e9f, 1e9f), uv_hi(-1e9f, -1e9f);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    if (mesh.normals[i].y() < -0.99f) {
      uv_lo = uv_lo.cwiseMin(mesh.uvs[i]);
      uv_hi = uv_hi.cwiseMax(mesh.uvs[i]);
    }
  }
  const auto& tex = *mesh.materials[0].texture;
  const int w = static_cast<int>(std::lround(525.0 * m.info.size.x()));
  const int h = static_cast<int>(std::lround(525.0 * m.info.size.z()));
  // Area-average the texture (like a well-antialiased render).
  cv::Mat full(tex.height, tex.width, CV_8UC3, const_cast<std::uint8_t*>(tex.rgb.data()));
  const int x0 = static_cast<int>(uv_lo.x() * tex.width), x1 = static_cast<int>(uv_hi.x() * tex.width);
  const int y0 = static_cast<int>((1 - uv_hi.y()) * tex.height), y1 = static_cast<int>((1 - uv_lo.y()) * tex.height);
  cv::Mat face;
  cv::resize(full(cv::Rect(x0, y0, x1 - x0, y1 - y0)), face, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  cv::Mat frame(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  face.copyTo(frame(cv::Rect((640 - w) / 2, (480 - h) / 2, w, h)));
  cv::Mat grey;
  cv::cvtColor(frame, grey, cv::COLOR_RGB2GRAY);
  *face_w = w;
  *face_h = h;
  return grey;
}

TEST(Procedural, GroceryFrontFacesAreRichInOrbKeypointsAtOneMetre) {
  for (int i = 0; i < 4; ++i) {
    const Model& m = Models()[i];
    SCOPED_TRACE(m.name);
    int w = 0, h = 0;
    const cv::Mat img = FrontFaceAtOneMetre(m, &w, &h);
    std::vector<cv::KeyPoint> kps;
    cv::ORB::create(1000)->detect(img, kps);
    EXPECT_GE(kps.size(), 300u) << "face " << w << "x" << h << " px";
    std::cout << m.name << ": " << kps.size() << " ORB keypoints on a " << w << "x" << h << " px face\n";
    // The faces differ between boxes (own labels): textures are not identical.
    if (i > 0) {
      EXPECT_FALSE(Models()[i].mesh.materials[0].texture->rgb == Models()[0].mesh.materials[0].texture->rgb);
    }
  }
}

TEST(Procedural, TexturesAboutOneKilopixelPerFace) {
  for (int i = 0; i < 6; ++i) {
    const auto& t = *Models()[i].mesh.materials[0].texture;
    EXPECT_GE(std::max(t.width, t.height), 1024) << Models()[i].name;
    EXPECT_LE(std::max(t.width, t.height), 4096) << Models()[i].name;
  }
}

TEST(Procedural, TexturesKindsDeterministicAndDistinct) {
  for (const char* kind : {"wood", "checker", "plain", "noise", "concrete", "carpet"}) {
    SCOPED_TRACE(kind);
    const Texture a = ProceduralTexture(kind, 64, 3);
    const Texture b = ProceduralTexture(kind, 64, 3);
    const Texture c = ProceduralTexture(kind, 64, 4);
    EXPECT_EQ(a.width, 64);
    EXPECT_EQ(a.height, 64);
    EXPECT_TRUE(a.rgb == b.rgb);
    EXPECT_FALSE(a.rgb == c.rgb);
    if (std::string(kind) != "plain") {
      std::set<int> values(a.rgb.begin(), a.rgb.end());
      EXPECT_GT(values.size(), 2u);
    }
  }
}

TEST(Procedural, UnknownTextureKindNamesValidList) {
  try {
    ProceduralTexture("marble", 32, 1);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("marble"), std::string::npos);
    EXPECT_NE(msg.find("concrete"), std::string::npos);
  }
}

TEST(Procedural, TriangulatePolygonWithHolesCoversTheArea) {
  RandomStream rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const float R = static_cast<float>(rng.Uniform(1.0, 2.0));
    const int nh = rng.UniformInt(0, 4);
    Polygon2 outer = CirclePolygon({0.f, 0.f}, R, rng.UniformInt(8, 40));
    std::vector<Polygon2> holes;
    double hole_area = 0;
    for (int k = 0; k < nh; ++k) {
      const float a = 2 * 3.14159265f * k / std::max(1, nh) + static_cast<float>(rng.Uniform(0, 0.3));
      const float r = static_cast<float>(rng.Uniform(0.1, 0.25)) * R;
      const int n = rng.UniformInt(4, 16);
      holes.push_back(CirclePolygon(0.55f * R * Eigen::Vector2f(std::cos(a), std::sin(a)), r, n));
      hole_area += 0.5 * n * r * r * std::sin(2 * M_PI / n);
    }
    const int no = static_cast<int>(outer.size());
    const double outer_area = 0.5 * no * R * R * std::sin(2 * M_PI / no);
    std::vector<Eigen::Vector2f> pts;
    const auto tris = TriangulatePolygon(outer, holes, &pts);
    double area = 0;
    for (const auto& t : tris) {
      const Eigen::Vector2f e1 = pts[t[1]] - pts[t[0]], e2 = pts[t[2]] - pts[t[0]];
      const double a = 0.5 * (e1.x() * e2.y() - e1.y() * e2.x());
      EXPECT_GT(a, 0.0);  // counter-clockwise
      area += a;
    }
    EXPECT_NEAR(area, outer_area - hole_area, 1e-4 * outer_area) << "trial " << trial;
  }
}

TEST(Procedural, ExtrusionIsClosed) {
  // Every edge of a closed extrusion appears exactly twice, once in each direction... except
  // where caps meet flat-shaded sides (split vertices): check per position instead.
  Mesh m = ExtrudePolygon(CirclePolygon({0.f, 0.f}, 1.f, 12), {CirclePolygon({0.f, 0.f}, 0.4f, 6)}, 0.f, 0.5f);
  std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> edges;
  auto key = [&](int i) { const auto& p = m.positions[i]; return std::array<float, 3>{p.x(), p.y(), p.z()}; };
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) edges[{key(t[k]), key(t[(k + 1) % 3])}] += 1;
  }
  for (const auto& [e, n] : edges) {
    const auto rev = edges.find({e.second, e.first});
    ASSERT_NE(rev, edges.end());
    EXPECT_EQ(n, rev->second);
  }
  // Volume by divergence theorem = area * height.
  double vol = 0;
  for (const auto& t : m.triangles) {
    vol += m.positions[t[0]].cast<double>().dot(m.positions[t[1]].cast<double>().cross(m.positions[t[2]].cast<double>())) / 6.0;
  }
  const double area = 0.5 * 12 * std::sin(2 * M_PI / 12) - 0.5 * 6 * 0.16 * std::sin(2 * M_PI / 6);
  EXPECT_NEAR(vol, area * 0.5, 1e-5);
}

TEST(Procedural, BuildsQuickly) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto models = BuiltinModels();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(s, 10.0);
  std::cout << "BuiltinModels() took " << s << " s\n";
}

}  // namespace
}  // namespace testbed
