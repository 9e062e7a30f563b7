// Paper 004's nine items (see sharework_items.h). Sizes follow the real objects of the
// SHAREWORK validation (Fig. 12): a 0.5 m aluminium bar, a 0.3 m F-clamp, a 0.33 m
// caulking gun, a 0.33 m hammer, a cordless drill 0.25 m tall, 0.4 m tongs, a 0.2 m
// rotary disk and the Goizper ZPGI servo rotary table (0.24 m housing).
#include "models/sharework_items.h"

#include <cmath>

#include "models/primitives.h"
#include "models/procedural.h"

namespace testbed {
namespace {

constexpr float kPiF = 3.14159265358979323846f;
const Eigen::Vector3f kSteelColor(0.62f, 0.63f, 0.66f);
const Eigen::Vector3f kAluminiumColor(0.76f, 0.77f, 0.79f);
const Eigen::Vector3f kDarkSteelColor(0.42f, 0.43f, 0.47f);

Mesh Painted(Mesh m, const Eigen::Vector3f& color, const char* name) {
  SetSingleColor(&m, color);
  m.materials[0].name = name;
  return m;
}

Eigen::Isometry3f At(float x, float y, float z, const Eigen::Matrix3f& r = Eigen::Matrix3f::Identity()) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.linear() = r;
  t.translation() = Eigen::Vector3f(x, y, z);
  return t;
}

// Cylinder axes: MakeCylinder runs along z; these turn it along x or y.
Eigen::Matrix3f AlongX() { return Eigen::AngleAxisf(kPiF / 2, Eigen::Vector3f::UnitY()).toRotationMatrix(); }
Eigen::Matrix3f AlongY() { return Eigen::AngleAxisf(-kPiF / 2, Eigen::Vector3f::UnitX()).toRotationMatrix(); }

Model Item(int id, const char* name, Mesh mesh) {
  const Eigen::AlignedBox3f box = mesh.BoundingBox();
  const Eigen::Vector3f shift(-box.center().x(), -box.center().y(), -box.min().z());
  for (auto& p : mesh.positions) p += shift;
  return BuiltinModel(id, name, "sharework", std::move(mesh));
}

Mesh Bar() { return Painted(MakeBox({0.50f, 0.04f, 0.04f}), kAluminiumColor, "profile"); }

Mesh Clamp() {
  Mesh m;
  m.Append(Painted(MakeBox({0.30f, 0.022f, 0.010f}), kSteelColor, "rail"), At(0, 0, 0.015f));
  const Eigen::Vector3f red(0.75f, 0.12f, 0.10f);
  m.Append(Painted(MakeBox({0.025f, 0.12f, 0.03f}), red, "fixed_jaw"), At(-0.14f, -0.05f, 0.015f));
  m.Append(Painted(MakeBox({0.03f, 0.10f, 0.03f}), red, "sliding_jaw"), At(0.0f, -0.04f, 0.015f));
  m.Append(Painted(MakeCylinder(0.014f, 0.10f, 24), Eigen::Vector3f(0.1f, 0.1f, 0.1f), "handle"),
           At(0.0f, -0.09f, 0.015f, AlongY()));
  return m;
}

Mesh SiliconeGun() {
  Mesh m;
  m.Append(Painted(MakeCylinder(0.027f, 0.22f, 32), Eigen::Vector3f(0.92f, 0.92f, 0.88f), "cartridge"),
           At(-0.13f, 0, 0.027f, AlongX()));
  m.Append(Painted(MakeBox({0.33f, 0.012f, 0.012f}), kSteelColor, "frame"), At(0.0f, 0.033f, 0.027f));
  m.Append(Painted(MakeBox({0.035f, 0.13f, 0.025f}), Eigen::Vector3f(0.12f, 0.25f, 0.7f), "handle"),
           At(0.12f, -0.085f, 0.027f));
  m.Append(Painted(MakeBox({0.02f, 0.10f, 0.015f}), kSteelColor, "trigger"), At(0.085f, -0.07f, 0.027f));
  return m;
}

Mesh Hammer() {
  Mesh m;
  m.Append(Painted(MakeBox({0.30f, 0.032f, 0.026f}), Eigen::Vector3f(0.85f, 0.72f, 0.12f), "handle"),
           At(0, 0, 0.015f));
  m.Append(Painted(MakeBox({0.032f, 0.12f, 0.03f}), kDarkSteelColor, "head"), At(0.15f, 0.02f, 0.015f));
  return m;
}

Mesh Drill() {
  Mesh m;
  const Eigen::Vector3f green(0.10f, 0.55f, 0.30f), black(0.08f, 0.08f, 0.08f);
  m.Append(Painted(MakeBox({0.11f, 0.08f, 0.07f}), black, "battery"), At(0, 0, 0.035f));
  m.Append(Painted(MakeBox({0.045f, 0.055f, 0.12f}), green, "grip"), At(0, 0, 0.13f));
  m.Append(Painted(MakeCylinder(0.036f, 0.20f, 32), green, "body"), At(-0.07f, 0, 0.225f, AlongX()));
  m.Append(Painted(MakeCylinder(0.02f, 0.05f, 24), black, "chuck"), At(0.13f, 0, 0.225f, AlongX()));
  return m;
}

Mesh Tongs() {
  Mesh m;
  const float t = 0.012f;
  for (int s : {-1, 1}) {
    Polygon2 arm = {{-0.20f, s * 0.012f}, {0.16f, s * 0.045f}, {0.16f, s * 0.065f}, {-0.20f, s * 0.030f}};
    if (s < 0) arm = {arm[3], arm[2], arm[1], arm[0]};
    m.Append(Painted(ExtrudePolygon(arm, {}, 0, t), kDarkSteelColor, "arm"));
    Polygon2 jaw = {{0.16f, s * 0.045f}, {0.20f, s * 0.035f}, {0.20f, s * 0.060f}, {0.16f, s * 0.065f}};
    if (s < 0) jaw = {jaw[3], jaw[2], jaw[1], jaw[0]};
    m.Append(Painted(ExtrudePolygon(jaw, {}, 0, 2 * t), kDarkSteelColor, "jaw"));
  }
  m.Append(Painted(ExtrudePolygon(CirclePolygon({-0.20f, 0.f}, 0.032f, 32), {}, 0, t), kDarkSteelColor, "hinge"));
  return m;
}

Mesh RotaryDisk() {
  std::vector<Polygon2> holes = {CirclePolygon({0.f, 0.f}, 0.025f, 32)};
  for (int k = 0; k < 6; ++k) {
    const float a = 2 * kPiF * k / 6;
    holes.push_back(CirclePolygon({0.065f * std::cos(a), 0.065f * std::sin(a)}, 0.011f, 20));
  }
  return Painted(ExtrudePolygon(CirclePolygon({0.f, 0.f}, 0.10f, 64), holes, 0, 0.03f), kDarkSteelColor, "disk");
}

Mesh RotaryTableLowerAssembly() {
  Mesh m;
  const Eigen::Vector3f housing(0.33f, 0.38f, 0.50f);
  m.Append(Painted(MakeBox({0.24f, 0.24f, 0.11f}), housing, "housing"), At(0, 0, 0.055f));
  m.Append(Painted(MakeCylinder(0.045f, 0.16f, 32), Eigen::Vector3f(0.1f, 0.1f, 0.12f), "motor"),
           At(0.12f, 0, 0.055f, AlongX()));
  m.Append(Painted(MakeCylinder(0.085f, 0.02f, 48), kSteelColor, "flange"), At(0, 0, 0.11f));
  return m;
}

Mesh RotaryTableFull() {
  Mesh m = RotaryTableLowerAssembly();
  m.Append(RotaryDisk(), At(0, 0, 0.13f));
  return m;
}

}  // namespace

std::vector<Model> ShareworkItems() {
  std::vector<Model> items;
  items.push_back(Item(50, "sw_bar", Bar()));
  items.push_back(Item(51, "sw_clamp", Clamp()));
  items.push_back(Item(52, "sw_silicone_gun", SiliconeGun()));
  items.push_back(Item(53, "sw_hammer", Hammer()));
  items.push_back(Item(54, "sw_drill", Drill()));
  items.push_back(Item(55, "sw_tongs", Tongs()));
  items.push_back(Item(56, "sw_rotary_disk", RotaryDisk()));
  items.push_back(Item(57, "sw_rotary_table_la", RotaryTableLowerAssembly()));
  items.push_back(Item(58, "sw_rotary_table_full", RotaryTableFull()));
  return items;
}

}  // namespace testbed
