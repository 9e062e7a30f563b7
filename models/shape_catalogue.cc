// Paper 002's object set (see shape_catalogue.h): 32 procedural shapes, ids 18-49, and
// the group of every model of the set. Sizes are those of table-top objects (5-25 cm).
// Pure functions of their recipes (no random draws).
#include "models/shape_catalogue.h"

#include <cmath>
#include <map>

#include "models/primitives.h"
#include "models/procedural.h"

namespace testbed {
namespace {

constexpr float kPiF = 3.14159265358979323846f;
using Profile = std::vector<Eigen::Vector2f>;  // (radius, z) from bottom to top, metres

Eigen::Isometry3f At(float x, float y, float z, const Eigen::Matrix3f& r = Eigen::Matrix3f::Identity()) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.linear() = r;
  t.translation() = Eigen::Vector3f(x, y, z);
  return t;
}
Eigen::Matrix3f Rot(float deg, const Eigen::Vector3f& axis) {
  return Eigen::AngleAxisf(deg * kPiF / 180, axis.normalized()).toRotationMatrix();
}
Eigen::Matrix3f AlongX() { return Rot(90, Eigen::Vector3f::UnitY()); }
Eigen::Matrix3f AlongY() { return Rot(-90, Eigen::Vector3f::UnitX()); }

// Surface of revolution about z of `profile`; a point with radius 0 is a pole, and a
// first / last ring of radius > 0 is closed by a flat cap. Smooth normals.
Mesh Lathe(const Profile& profile, int segments) {
  Mesh m;
  std::vector<int> ring_start;
  for (const Eigen::Vector2f& p : profile) {
    ring_start.push_back(static_cast<int>(m.positions.size()));
    const int n = p.x() < 1e-6f ? 1 : segments;
    for (int i = 0; i < n; ++i) {
      const float a = 2 * kPiF * static_cast<float>(i) / static_cast<float>(segments);
      m.positions.emplace_back(p.x() * std::cos(a), p.x() * std::sin(a), p.y());
    }
  }
  auto vid = [&](size_t ring, int i) {
    return profile[ring].x() < 1e-6f ? ring_start[ring] : ring_start[ring] + (i % segments);
  };
  for (size_t r = 0; r + 1 < profile.size(); ++r) {
    for (int i = 0; i < segments; ++i) {
      const int a = vid(r, i), b = vid(r, i + 1), c = vid(r + 1, i + 1), d = vid(r + 1, i);
      if (a != b) m.triangles.emplace_back(a, b, c);
      if (c != d) m.triangles.emplace_back(a, c, d);
    }
  }
  for (int end = 0; end < 2; ++end) {
    const size_t r = end == 0 ? 0 : profile.size() - 1;
    if (profile[r].x() < 1e-6f) continue;
    const int centre = static_cast<int>(m.positions.size());
    m.positions.emplace_back(0.f, 0.f, profile[r].y());
    for (int i = 0; i < segments; ++i) {
      const int a = vid(r, i), b = vid(r, i + 1);
      if (end == 0) m.triangles.emplace_back(centre, b, a);
      else m.triangles.emplace_back(centre, a, b);
    }
  }
  m.materials.resize(1);
  m.ComputeVertexNormals();
  return m;
}

Profile Ellipse(float rx, float rz, int steps, float from_deg = 0, float to_deg = 180) {
  Profile p;
  for (int k = 0; k <= steps; ++k) {
    const float t = (from_deg + (to_deg - from_deg) * static_cast<float>(k) / steps) * kPiF / 180;
    p.emplace_back(std::abs(rx * std::sin(t)) < 1e-6f ? 0.f : rx * std::sin(t), rz * (1 - std::cos(t)));
  }
  return p;
}

Polygon2 Rect(float w, float h) { return {{-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}}; }
Polygon2 Reversed(Polygon2 p) { return Polygon2(p.rbegin(), p.rend()); }
Mesh Plate(const Polygon2& outer, const std::vector<Polygon2>& holes, float thickness) {
  return ExtrudePolygon(outer, holes, 0.f, thickness);
}
Polygon2 Star(int points, float r_out, float r_in) {
  Polygon2 p;
  for (int k = 0; k < 2 * points; ++k) {
    const float a = kPiF * static_cast<float>(k) / static_cast<float>(points);
    const float r = k % 2 == 0 ? r_out : r_in;
    p.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return p;
}
Polygon2 Gear(int teeth, float r_root, float r_tip) {
  Polygon2 p;
  for (int k = 0; k < teeth; ++k) {
    for (int s = 0; s < 4; ++s) {
      const float a = 2 * kPiF * (static_cast<float>(k) + 0.25f * static_cast<float>(s)) / static_cast<float>(teeth);
      const float r = (s == 1 || s == 2) ? r_tip : r_root;
      p.emplace_back(r * std::cos(a), r * std::sin(a));
    }
  }
  return p;
}

// ---- geometrically complex (concave, many local features) ----
Mesh Angel() {  // stand-in for the paper's Angel figurine
  Mesh m = Lathe({{0.035f, 0}, {0.03f, 0.04f}, {0.018f, 0.09f}, {0.012f, 0.11f}, {0, 0.112f}}, 40);
  m.Append(Lathe(Ellipse(0.017f, 0.017f, 12), 28), At(0, 0, 0.108f));  // head
  const Polygon2 wing = {{0, 0}, {0.05f, 0.02f}, {0.065f, 0.06f}, {0.03f, 0.05f}, {0.005f, 0.03f}};
  for (int side = -1; side <= 1; side += 2) {
    Mesh w = Plate(wing, {}, 0.006f);
    if (side < 0) for (auto& p : w.positions) p.x() = -p.x();
    if (side < 0) for (auto& t : w.triangles) std::swap(t[1], t[2]);
    w.ComputeVertexNormals();
    m.Append(w, At(0.004f * side, -0.012f, 0.055f, Rot(90, Eigen::Vector3f::UnitX())));
  }
  return m;
}
Mesh Birds() {  // stand-in for the paper's Birds: two birds on a base
  Mesh m = Plate(Rect(0.14f, 0.06f), {}, 0.012f);
  for (int k = 0; k < 2; ++k) {
    const float x = -0.03f + 0.06f * k, yaw = k == 0 ? 20.f : -35.f;
    const Eigen::Matrix3f r = Rot(yaw, Eigen::Vector3f::UnitZ());
    m.Append(Lathe(Ellipse(0.018f, 0.028f, 10), 24), At(x, 0, 0.012f, r * AlongX()));
    m.Append(Lathe(Ellipse(0.012f, 0.012f, 8), 20), At(x + r(0, 0) * 0.025f, r(1, 0) * 0.025f, 0.038f));
    m.Append(Lathe({{0.004f, 0}, {0, 0.012f}}, 12), At(x + r(0, 0) * 0.036f, r(1, 0) * 0.036f, 0.05f, r * AlongX()));
    m.Append(Plate({{0, -0.01f}, {0.03f, 0}, {0, 0.01f}}, {}, 0.004f), At(x - r(0, 0) * 0.045f, -r(1, 0) * 0.045f, 0.03f, r));
  }
  return m;
}
Mesh GearWheel() {
  return Plate(Gear(14, 0.045f, 0.055f), {Reversed(CirclePolygon({0, 0}, 0.012f, 24))}, 0.02f);
}
Mesh PipeElbow() {
  Mesh m = MakeCylinder(0.016f, 0.09f, 28);
  m.Append(MakeCylinder(0.016f, 0.09f, 28), At(0, 0, 0.09f, AlongX()));
  m.Append(Lathe(Ellipse(0.019f, 0.019f, 10), 28), At(0, 0, 0.071f));
  m.Append(MakeCylinder(0.022f, 0.015f, 28), At(0.085f, 0, 0.09f, AlongX()));
  return m;
}
Mesh ToyChair() {
  Mesh m;
  for (float x : {-0.03f, 0.03f})
    for (float y : {-0.03f, 0.03f}) m.Append(MakeBox({0.008f, 0.008f, 0.05f}), At(x, y, 0.025f));
  m.Append(MakeBox({0.07f, 0.07f, 0.008f}), At(0, 0, 0.054f));
  m.Append(MakeBox({0.07f, 0.008f, 0.06f}), At(0, 0.031f, 0.088f));
  m.Append(MakeBox({0.05f, 0.006f, 0.01f}), At(0, 0.031f, 0.105f));
  return m;
}
Mesh Stairs() {
  const Polygon2 side = {{0, 0}, {0.12f, 0}, {0.12f, 0.03f}, {0.08f, 0.03f}, {0.08f, 0.06f},
                         {0.04f, 0.06f}, {0.04f, 0.09f}, {0, 0.09f}};
  return Plate(side, {}, 0.06f);
}
Mesh CrossFitting() {
  Mesh m = MakeCylinder(0.014f, 0.12f, 24);
  m.Append(MakeCylinder(0.014f, 0.12f, 24), At(-0.06f, 0, 0.06f, AlongX()));
  m.Append(MakeCylinder(0.014f, 0.06f, 24), At(0, 0, 0.06f, AlongY()));
  m.Append(MakeBox({0.04f, 0.04f, 0.04f}), At(0, 0, 0.06f));
  return m;
}
Mesh StarBracket() {
  Mesh m = Plate(Star(5, 0.06f, 0.028f), {Reversed(CirclePolygon({0, 0}, 0.008f, 20))}, 0.01f);
  m.Append(Plate(CirclePolygon({0, 0}, 0.018f, 28), {Reversed(CirclePolygon({0, 0}, 0.008f, 20))}, 0.03f),
           At(0, 0, 0.01f));
  return m;
}

// ---- cylindrical ----
Mesh NeutralBottle() {  // stand-in for the paper's Neutral bottle
  Mesh m = Lathe({{0.032f, 0}, {0.034f, 0.01f}, {0.034f, 0.13f}, {0.026f, 0.155f}, {0.012f, 0.165f}, {0.012f, 0.175f}}, 40);
  m.Append(MakeCylinder(0.014f, 0.02f, 28), At(0, 0, 0.175f));
  return m;
}
Mesh PringlesTube() {  // stand-in for the paper's Pringles can
  Mesh m = MakeCylinder(0.037f, 0.23f, 48);
  m.Append(MakeCylinder(0.039f, 0.012f, 48), At(0, 0, 0.225f));
  return m;
}
Mesh HandSoap() {  // stand-in for the paper's Hand soap dispenser
  Mesh m = Lathe({{0.03f, 0}, {0.032f, 0.01f}, {0.032f, 0.11f}, {0.02f, 0.125f}, {0.012f, 0.13f}}, 40);
  m.Append(MakeCylinder(0.008f, 0.03f, 20), At(0, 0, 0.13f));
  m.Append(MakeBox({0.05f, 0.014f, 0.012f}), At(0.018f, 0, 0.166f));
  return m;
}
Mesh PipeSection() {
  return Plate(CirclePolygon({0, 0}, 0.03f, 48), {Reversed(CirclePolygon({0, 0}, 0.024f, 48))}, 0.1f);
}
Mesh SprayCan() {
  Mesh m = Lathe({{0.026f, 0}, {0.029f, 0.006f}, {0.029f, 0.15f}, {0.02f, 0.165f}, {0.012f, 0.168f}}, 40);
  m.Append(MakeCylinder(0.024f, 0.04f, 32), At(0, 0, 0.155f));
  return m;
}
Mesh RollingPin() {
  Mesh m = MakeCylinder(0.025f, 0.18f, 40);
  for (float x : {-0.09f, 0.09f}) m.Append(MakeCylinder(0.01f, 0.05f, 20), At(x < 0 ? x - 0.05f : x, 0, 0, AlongX()));
  Mesh out;
  out.Append(m, At(-0.09f, 0, 0.025f, AlongX()));
  return out;
}
Mesh Candle() {
  Mesh m = Lathe({{0.011f, 0}, {0.011f, 0.2f}, {0.006f, 0.21f}, {0, 0.215f}}, 32);
  m.Append(MakeCylinder(0.03f, 0.01f, 36), At(0, 0, 0));
  return m;
}
Mesh GlassJar() {
  Mesh m = Lathe({{0.04f, 0}, {0.045f, 0.01f}, {0.045f, 0.08f}, {0.036f, 0.095f}, {0.036f, 0.1f}}, 44);
  m.Append(MakeCylinder(0.039f, 0.015f, 44), At(0, 0, 0.1f));
  return m;
}

// ---- flat or box-shaped ----
Mesh Button() {  // stand-in for the paper's (large) button
  std::vector<Polygon2> holes;
  for (int k = 0; k < 4; ++k) {
    const float a = kPiF / 4 + kPiF / 2 * k;
    holes.push_back(Reversed(CirclePolygon({0.012f * std::cos(a), 0.012f * std::sin(a)}, 0.005f, 16)));
  }
  Mesh m = Plate(CirclePolygon({0, 0}, 0.04f, 48), holes, 0.006f);
  m.Append(Plate(CirclePolygon({0, 0}, 0.04f, 48), {Reversed(CirclePolygon({0, 0}, 0.032f, 48))}, 0.004f),
           At(0, 0, 0.006f));
  return m;
}
Mesh BrakeDisc() {  // stand-in for the paper's brake disc
  std::vector<Polygon2> holes = {Reversed(CirclePolygon({0, 0}, 0.06f, 48))};
  for (int k = 0; k < 8; ++k) {
    const float a = 2 * kPiF * k / 8;
    holes.push_back(Reversed(CirclePolygon({0.085f * std::cos(a), 0.085f * std::sin(a)}, 0.006f, 12)));
  }
  Mesh m = Plate(CirclePolygon({0, 0}, 0.11f, 72), holes, 0.012f);
  std::vector<Polygon2> bolts = {Reversed(CirclePolygon({0, 0}, 0.02f, 32))};
  for (int k = 0; k < 5; ++k) {
    const float a = 2 * kPiF * k / 5;
    bolts.push_back(Reversed(CirclePolygon({0.04f * std::cos(a), 0.04f * std::sin(a)}, 0.005f, 12)));
  }
  m.Append(Plate(CirclePolygon({0, 0}, 0.062f, 48), bolts, 0.03f));
  return m;
}
Mesh Psu() {  // stand-in for the paper's PSU (power supply unit)
  Mesh m = MakeBox({0.15f, 0.14f, 0.086f});
  Mesh out;
  out.Append(m, At(0, 0, 0.043f));
  out.Append(Plate(CirclePolygon({0, 0}, 0.06f, 48), {Reversed(CirclePolygon({0, 0}, 0.055f, 48))}, 0.004f),
             At(0, 0, 0.086f));
  out.Append(MakeBox({0.03f, 0.004f, 0.02f}), At(0.04f, -0.072f, 0.03f));
  out.Append(MakeBox({0.05f, 0.01f, 0.03f}), At(-0.03f, -0.075f, 0.05f));
  return out;
}
Mesh Washer() { return Plate(CirclePolygon({0, 0}, 0.035f, 48), {Reversed(CirclePolygon({0, 0}, 0.015f, 32))}, 0.004f); }
Mesh CoverPlate() {
  std::vector<Polygon2> holes;
  for (float x : {-0.065f, 0.065f})
    for (float y : {-0.035f, 0.035f}) holes.push_back(Reversed(CirclePolygon({x, y}, 0.004f, 12)));
  holes.push_back(Reversed(Rect(0.04f, 0.02f)));
  return Plate(Rect(0.16f, 0.09f), holes, 0.004f);
}
Mesh FloorTile() { return Plate(Rect(0.1f, 0.1f), {}, 0.008f); }
Mesh Ruler() { return Plate({{-0.15f, -0.015f}, {0.15f, -0.015f}, {0.15f, 0.012f}, {-0.15f, 0.018f}}, {}, 0.003f); }
Mesh HingePlate() {
  Mesh m = Plate(Rect(0.04f, 0.08f), {Reversed(CirclePolygon({0, 0.02f}, 0.004f, 12))}, 0.003f);
  Mesh out;
  out.Append(m, At(-0.024f, 0, 0));
  out.Append(m, At(0.024f, 0, 0));
  out.Append(MakeCylinder(0.005f, 0.08f, 20), At(0, -0.04f, 0.005f, AlongY()));
  return out;
}

// ---- convex ----
Mesh Ball() { return Lathe(Ellipse(0.035f, 0.035f, 24), 48); }
Mesh Egg() {
  Profile p = Ellipse(0.025f, 0.025f, 12, 0, 90);
  for (int k = 1; k <= 12; ++k) {
    const float t = 90.f + 90.f * static_cast<float>(k) / 12;
    p.emplace_back(std::abs(std::sin(t * kPiF / 180)) < 1e-6f ? 0.f : 0.025f * std::sin(t * kPiF / 180),
                   0.025f - 0.038f * std::cos(t * kPiF / 180));
  }
  return Lathe(p, 40);
}
Mesh Dome() { return Lathe(Ellipse(0.05f, 0.045f, 16, 90, 180), 48); }
Mesh Cone() { return Lathe({{0.04f, 0}, {0, 0.09f}}, 48); }
Mesh HexPrism() { return Plate(CirclePolygon({0, 0}, 0.035f, 6), {}, 0.08f); }
Mesh SoapBar() {
  Polygon2 p;
  for (int k = 0; k < 32; ++k) {
    const float a = 2 * kPiF * k / 32;
    p.emplace_back(0.045f * std::cos(a), 0.03f * std::sin(a));
  }
  return Plate(p, {}, 0.025f);
}
Mesh Wedge() {
  Mesh m = Plate({{-0.05f, 0}, {0.05f, 0}, {0.05f, 0.008f}, {-0.05f, 0.05f}}, {}, 0.06f);  // a door wedge
  Mesh out;
  out.Append(m, At(0, -0.03f, 0, Rot(90, Eigen::Vector3f::UnitX())));
  return out;
}
Mesh Lemon() {
  Mesh m = Lathe({{0, 0}, {0.006f, 0.004f}, {0.022f, 0.02f}, {0.03f, 0.045f}, {0.022f, 0.07f}, {0.006f, 0.086f}, {0, 0.09f}}, 40);
  Mesh out;
  out.Append(m, At(-0.045f, 0, 0.03f, AlongX()));
  return out;
}

struct Recipe {
  const char* name;
  ShapeGroup group;
  Mesh (*make)();
  Eigen::Vector3f color;
  bool round;  // a surface of revolution about z: continuous symmetry
};

const std::vector<Recipe>& Recipes() {
  using G = ShapeGroup;
  static const std::vector<Recipe> r = {
      {"angel_figure", G::kComplex, Angel, {0.85f, 0.82f, 0.75f}, false},
      {"birds_on_base", G::kComplex, Birds, {0.55f, 0.45f, 0.35f}, false},
      {"gear_wheel", G::kComplex, GearWheel, {0.6f, 0.6f, 0.62f}, false},
      {"pipe_elbow", G::kComplex, PipeElbow, {0.8f, 0.8f, 0.8f}, false},
      {"toy_chair", G::kComplex, ToyChair, {0.6f, 0.4f, 0.2f}, false},
      {"stairs_block", G::kComplex, Stairs, {0.3f, 0.5f, 0.7f}, false},
      {"cross_fitting", G::kComplex, CrossFitting, {0.7f, 0.6f, 0.3f}, false},
      {"star_bracket", G::kComplex, StarBracket, {0.5f, 0.5f, 0.55f}, false},
      {"neutral_bottle", G::kCylindrical, NeutralBottle, {0.9f, 0.9f, 0.92f}, true},
      {"pringles_tube", G::kCylindrical, PringlesTube, {0.8f, 0.2f, 0.15f}, true},
      {"hand_soap", G::kCylindrical, HandSoap, {0.3f, 0.6f, 0.8f}, false},
      {"pipe_section", G::kCylindrical, PipeSection, {0.85f, 0.85f, 0.85f}, true},
      {"spray_can", G::kCylindrical, SprayCan, {0.2f, 0.3f, 0.6f}, true},
      {"rolling_pin", G::kCylindrical, RollingPin, {0.8f, 0.65f, 0.45f}, false},
      {"candle", G::kCylindrical, Candle, {0.95f, 0.92f, 0.85f}, true},
      {"glass_jar", G::kCylindrical, GlassJar, {0.7f, 0.75f, 0.7f}, true},
      {"button_large", G::kFlat, Button, {0.25f, 0.2f, 0.15f}, false},
      {"brake_disc", G::kFlat, BrakeDisc, {0.45f, 0.45f, 0.47f}, false},
      {"psu_box", G::kFlat, Psu, {0.3f, 0.3f, 0.32f}, false},
      {"washer", G::kFlat, Washer, {0.7f, 0.7f, 0.72f}, true},
      {"cover_plate", G::kFlat, CoverPlate, {0.6f, 0.62f, 0.65f}, false},
      {"floor_tile", G::kFlat, FloorTile, {0.75f, 0.55f, 0.45f}, false},
      {"ruler", G::kFlat, Ruler, {0.85f, 0.8f, 0.3f}, false},
      {"hinge_plate", G::kFlat, HingePlate, {0.7f, 0.65f, 0.4f}, false},
      {"ball", G::kConvex, Ball, {0.9f, 0.4f, 0.2f}, true},
      {"egg", G::kConvex, Egg, {0.95f, 0.9f, 0.8f}, true},
      {"dome", G::kConvex, Dome, {0.5f, 0.7f, 0.5f}, true},
      {"cone", G::kConvex, Cone, {0.9f, 0.6f, 0.1f}, true},
      {"hex_prism", G::kConvex, HexPrism, {0.4f, 0.4f, 0.6f}, false},
      {"soap_bar", G::kConvex, SoapBar, {0.9f, 0.8f, 0.85f}, false},
      {"wedge", G::kConvex, Wedge, {0.6f, 0.5f, 0.4f}, false},
      {"lemon", G::kConvex, Lemon, {0.95f, 0.85f, 0.2f}, false},
  };
  return r;
}

}  // namespace

std::string ShapeGroupName(ShapeGroup g) {
  switch (g) {
    case ShapeGroup::kComplex: return "complex";
    case ShapeGroup::kConvex: return "convex";
    case ShapeGroup::kCylindrical: return "cylindrical";
    case ShapeGroup::kFlat: return "flat_or_box";
  }
  return "";
}

std::vector<Model> ShapeCatalogue() {
  std::vector<Model> out;
  int id = kShapeCatalogueFirstId;
  for (const Recipe& r : Recipes()) {
    Mesh mesh = r.make();
    SetSingleColor(&mesh, r.color);
    mesh.materials[0].name = r.name;
    const Eigen::AlignedBox3f box = mesh.BoundingBox();
    const Eigen::Vector3f shift(-box.center().x(), -box.center().y(), -box.min().z());
    for (auto& p : mesh.positions) p += shift;
    Model m = BuiltinModel(id++, r.name, ShapeGroupName(r.group), std::move(mesh));
    if (r.round) m.info.symmetries_continuous.push_back(ContinuousSymmetry{});
    out.push_back(std::move(m));
  }
  return out;
}

std::optional<ShapeGroup> PaperShapeGroup(const std::string& name) {
  using G = ShapeGroup;
  static const std::map<std::string, G> groups = [] {
    std::map<std::string, G> g = {
        // built-in table-top objects 1-16
        {"cereal_box", G::kFlat}, {"cracker_box", G::kFlat}, {"tea_box", G::kFlat},
        {"pasta_box", G::kFlat}, {"soup_can", G::kCylindrical}, {"bean_can", G::kCylindrical},
        {"screwdriver", G::kComplex}, {"e_driver", G::kComplex}, {"pliers", G::kComplex},
        {"wrench", G::kFlat}, {"stapler", G::kComplex}, {"block", G::kFlat}, {"box", G::kFlat},
        {"wooden_plank", G::kFlat}, {"disc_with_holes", G::kFlat}, {"bracket", G::kComplex},
        // shipped real scans
        {"stanford_bunny", G::kComplex}, {"khronos_avocado", G::kConvex}, {"ycb_cracker_box", G::kFlat},
        {"ycb_sugar_box", G::kFlat}, {"ycb_tomato_soup_can", G::kCylindrical},
        {"ycb_mustard_bottle", G::kCylindrical}, {"ycb_potted_meat_can", G::kFlat},
        {"ycb_bleach_cleanser", G::kCylindrical}, {"ycb_bowl", G::kComplex}, {"ycb_mug", G::kComplex},
        {"ycb_power_drill", G::kComplex}, {"ycb_foam_brick", G::kFlat}};
    for (const Recipe& r : Recipes()) g.emplace(r.name, r.group);
    return g;
  }();
  const auto it = groups.find(name);
  if (it == groups.end()) return std::nullopt;
  return it->second;
}

const std::vector<std::string>& PaperObjectSet() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = {"cereal_box", "cracker_box", "tea_box", "pasta_box", "soup_can", "bean_can",
                                  "screwdriver", "e_driver", "pliers", "wrench", "stapler", "block", "box",
                                  "wooden_plank", "disc_with_holes", "bracket"};
    for (const Recipe& r : Recipes()) n.push_back(r.name);
    n.push_back("stanford_bunny");  // the paper's Rabbit
    return n;
  }();
  return names;
}

}  // namespace testbed
