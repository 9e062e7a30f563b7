// The catalogue of built-in models (procedural.h): grocery boxes and cans with printed
// labels (label_art.h), tools and industrial parts made of primitives (primitives.h).
#include "models/procedural.h"
#include "models/shape_catalogue.h"
#include "models/sharework_items.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/random.h"
#include "models/label_art.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace {

using models_internal::DrawFlavourBadge;
using models_internal::DrawFlavourBand;
using models_internal::DrawPanel;
using models_internal::FlavourVariant;
using models_internal::RandomColor;
using models_internal::TextureFromRgbMat;

constexpr float kPi = 3.14159265358979323846f;

// ---------------------------------------------------------------------------------------
// Small helpers
void PlaceOnGround(Mesh* mesh) {
  const Eigen::AlignedBox3f box = mesh->BoundingBox();
  const Eigen::Vector3f c = box.center();
  const Eigen::Vector3f shift(-c.x(), -c.y(), -box.min().z());
  for (auto& p : mesh->positions) p += shift;
}

Mesh Colored(Mesh m, const Eigen::Vector3f& color, const std::string& name) {
  SetSingleColor(&m, color);
  m.materials[0].name = name;
  return m;
}

Eigen::Isometry3f Pose(const Eigen::Vector3f& t, const Eigen::Matrix3f& r = Eigen::Matrix3f::Identity()) {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = r;
  T.translation() = t;
  return T;
}

Eigen::Matrix3f RotX(float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitX()).toRotationMatrix(); }
Eigen::Matrix3f RotY(float a) { return Eigen::AngleAxisf(a, Eigen::Vector3f::UnitY()).toRotationMatrix(); }

// A rotation of 180 deg about the line through `point` along `axis` (obj_from_obj).
Eigen::Isometry3d HalfTurn(const Eigen::Vector3d& axis, const Eigen::Vector3d& point) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI, axis.normalized()).toRotationMatrix();
  T.translation() = point - T.linear() * point;
  // Clean round-off so the matrices are exact.
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = std::round(T.linear()(r, c) * 1e12) / 1e12;
  }
  return T;
}

Eigen::Isometry3d RotationAboutZ(double angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

// The three half-turns of a box centred at (0, 0, h/2) (distinct side lengths).
std::vector<Eigen::Isometry3d> BoxSymmetries(double h) {
  const Eigen::Vector3d c(0, 0, h / 2);
  return {HalfTurn(Eigen::Vector3d::UnitX(), c), HalfTurn(Eigen::Vector3d::UnitY(), c),
          HalfTurn(Eigen::Vector3d::UnitZ(), c)};
}

// ---------------------------------------------------------------------------------------
// Built-in models
struct BoxRecipe {
  int id;
  const char* name;
  const char* brand;
  float w, d, h;  // x, y, z extents in metres
  std::uint64_t seed;
};


Model GroceryBox(const BoxRecipe& r, const FlavourVariant* variant = nullptr) {
  RandomStream rng(HashKey({0x6B0Full, r.seed}));
  const float density = 1024.f / std::max({r.w, r.d, r.h});  // px per metre
  auto px = [&](float m) { return std::max(8, static_cast<int>(std::lround(m * density))); };
  const int W = px(r.w), D = px(r.d), H = px(r.h);
  const int AW = 2 * W + 2 * D, AH = H + W;  // top/bottom need W x D; row 2 height D but keep >= D
  const int row2 = D;
  cv::Mat atlas(H + row2, AW, CV_8UC3, cv::Scalar(255, 255, 255));
  (void)AH;
  // Regions (pixel rects) in face order +x, -x, +y, -y, +z, -z.
  const cv::Rect front(0, 0, W, H), back(W, 0, W, H), right(2 * W, 0, D, H), left(2 * W + D, 0, D, H);
  const cv::Rect top(0, H, W, D), bottom(W, H, W, D);
  const cv::Scalar base = RandomColor(rng);
  const cv::Scalar base2 = RandomColor(rng);
  DrawPanel(atlas, front, rng, r.brand, true, false, false, base);
  DrawPanel(atlas, back, rng, r.brand, false, true, true, base2);
  DrawPanel(atlas, right, rng, r.brand, false, false, true, base);
  DrawPanel(atlas, left, rng, r.brand, false, true, false, base2);
  DrawPanel(atlas, top, rng, r.brand, false, false, false, base);
  DrawPanel(atlas, bottom, rng, r.brand, false, true, false, base2);
  if (variant) {
    RandomStream vrng(HashKey({0xF1A7ull, variant->seed}));
    DrawFlavourBand(atlas, front, vrng, *variant, 0.58, 0.15);
    DrawFlavourBand(atlas, back, vrng, *variant, 0.745, 0.09);
    DrawFlavourBadge(atlas, right, *variant, 0.5, 0.22, 0.3);
    DrawFlavourBadge(atlas, left, *variant, 0.5, 0.22, 0.3);
  }
  const float aw = static_cast<float>(atlas.cols), ah = static_cast<float>(atlas.rows);
  auto uv = [&](const cv::Rect& q) {
    const float in = 0.5f;  // half-texel inset against bleeding
    return Eigen::Vector4f((q.x + in) / aw, 1.f - (q.y + q.height - in) / ah, (q.x + q.width - in) / aw,
                           1.f - (q.y + in) / ah);
  };
  // +x: right side, -x: left side, +y: back, -y: front.
  const std::array<Eigen::Vector4f, 6> rects = {uv(right), uv(left), uv(back), uv(front), uv(top), uv(bottom)};
  Model m = BuiltinModel(r.id, r.name, "box", MakeBox(Eigen::Vector3f(r.w, r.d, r.h), &rects));
  m.textured = true;
  m.mesh.materials[0].name = std::string(r.name) + "_label";
  m.mesh.materials[0].base_color.setOnes();
  m.mesh.materials[0].texture = std::make_shared<Texture>(TextureFromRgbMat(atlas));
  PlaceOnGround(&m.mesh);
  return m;
}

Model Can(int id, const char* name, const char* brand, std::uint64_t seed) {
  const float radius = 0.033f, height = 0.12f;
  RandomStream rng(HashKey({0xCA7ull, seed}));
  const int SW = 1536;  // side texture: circumference 0.207 m
  const int SH = static_cast<int>(std::lround(SW * height / (2 * kPi * radius)));
  const int C = 384;  // cap textures
  cv::Mat atlas(SH + C, SW, CV_8UC3, cv::Scalar(200, 200, 205));
  const cv::Scalar base = RandomColor(rng);
  // Two panels side by side around the can so that every view shows print.
  DrawPanel(atlas, cv::Rect(0, 0, SW / 2, SH), rng, brand, true, false, false, base);
  DrawPanel(atlas, cv::Rect(SW / 2, 0, SW - SW / 2, SH), rng, brand, false, true, true, base);
  // Rims.
  cv::rectangle(atlas, cv::Rect(0, 0, SW, SH / 30), cv::Scalar(190, 190, 195), cv::FILLED);
  cv::rectangle(atlas, cv::Rect(0, SH - SH / 30, SW, SH / 30), cv::Scalar(190, 190, 195), cv::FILLED);
  for (int k = 0; k < 2; ++k) {
    const cv::Point c(k * C + C / 2, SH + C / 2);
    cv::circle(atlas, c, C / 2 - 2, cv::Scalar(185, 185, 190), cv::FILLED, cv::LINE_AA);
    for (int ring = 1; ring < 6; ++ring) {
      cv::circle(atlas, c, C / 2 - 2 - ring * C / 16, cv::Scalar(150, 150, 155), 2, cv::LINE_AA);
    }
    if (k == 0) {  // pull tab on the lid
      cv::ellipse(atlas, cv::Point(c.x, c.y - C / 8), cv::Size(C / 10, C / 6), 90, 0, 360, cv::Scalar(120, 120, 125), 6, cv::LINE_AA);
    }
  }
  const float aw = static_cast<float>(atlas.cols), ah = static_cast<float>(atlas.rows);
  const Eigen::Vector4f side(0.f, 1.f - SH / ah, 1.f, 1.f);
  const Eigen::Vector4f top(0.f / aw, 0.f, C / aw, C / ah);
  const Eigen::Vector4f bottom(C / aw, 0.f, 2 * C / aw, C / ah);
  Model m = BuiltinModel(id, name, "can", MakeCylinder(radius, height, 96, &side, &top, &bottom));
  m.textured = true;
  m.mesh.materials[0].name = std::string(name) + "_label";
  m.mesh.materials[0].base_color.setOnes();
  m.mesh.materials[0].texture = std::make_shared<Texture>(TextureFromRgbMat(atlas));
  ContinuousSymmetry s;
  s.axis = Eigen::Vector3d::UnitZ();
  m.info.symmetries_continuous.push_back(s);
  return m;
}

Model Plain(int id, const char* name, const char* category, Mesh mesh) {
  PlaceOnGround(&mesh);
  return BuiltinModel(id, name, category, std::move(mesh));
}

const Eigen::Vector3f kSteel(0.62f, 0.63f, 0.66f);

Model Screwdriver() {
  // Lying along x, resting on the handle; handle radius 0.014.
  const float rh = 0.014f;
  Mesh m;
  Mesh handle = Colored(MakeCylinder(rh, 0.10f, 24), Eigen::Vector3f(0.85f, 0.12f, 0.10f), "handle");
  m.Append(handle, Pose(Eigen::Vector3f(-0.10f, 0, rh), RotY(kPi / 2)));
  Mesh collar = Colored(MakeCylinder(0.008f, 0.012f, 24), Eigen::Vector3f(0.1f, 0.1f, 0.1f), "collar");
  m.Append(collar, Pose(Eigen::Vector3f(0.0f, 0, rh), RotY(kPi / 2)));
  Mesh shaft = Colored(MakeCylinder(0.003f, 0.10f, 16), kSteel, "shaft");
  m.Append(shaft, Pose(Eigen::Vector3f(0.012f, 0, rh), RotY(kPi / 2)));
  // Flat blade tip: a thin box in the xy plane through the axis.
  Mesh blade = Colored(MakeBox(Eigen::Vector3f(0.012f, 0.007f, 0.0012f)), kSteel, "blade");
  m.Append(blade, Pose(Eigen::Vector3f(0.118f, 0, rh)));
  Model out = Plain(7, "screwdriver", "tool", m);
  // Half-turn about the shaft axis (x through z = rh).
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, rh)));
  return out;
}

Model EDriver() {
  Mesh m;
  const Eigen::Vector3f body_c(0.20f, 0.55f, 0.25f);
  // Grip standing on its battery pack, body on top, bit pointing +x.
  Mesh pack = Colored(MakeBox(Eigen::Vector3f(0.07f, 0.05f, 0.025f)), Eigen::Vector3f(0.12f, 0.12f, 0.13f), "battery");
  m.Append(pack, Pose(Eigen::Vector3f(0.0f, 0, 0.0125f)));
  Mesh grip = Colored(MakeBox(Eigen::Vector3f(0.032f, 0.036f, 0.11f)), body_c, "grip");
  m.Append(grip, Pose(Eigen::Vector3f(-0.008f, 0, 0.025f + 0.05f), RotY(-0.2f)));
  Mesh body = Colored(MakeCylinder(0.024f, 0.13f, 32), body_c, "body");
  m.Append(body, Pose(Eigen::Vector3f(-0.05f, 0, 0.15f), RotY(kPi / 2)));
  Mesh chuck = Colored(MakeCylinder(0.014f, 0.03f, 24), Eigen::Vector3f(0.12f, 0.12f, 0.13f), "chuck");
  m.Append(chuck, Pose(Eigen::Vector3f(0.08f, 0, 0.15f), RotY(kPi / 2)));
  Mesh bit = Colored(MakeCylinder(0.003f, 0.035f, 6), kSteel, "bit");
  m.Append(bit, Pose(Eigen::Vector3f(0.11f, 0, 0.15f), RotY(kPi / 2)));
  Mesh trigger = Colored(MakeBox(Eigen::Vector3f(0.012f, 0.012f, 0.025f)), Eigen::Vector3f(0.12f, 0.12f, 0.13f), "trigger");
  m.Append(trigger, Pose(Eigen::Vector3f(0.012f, 0, 0.115f)));
  return Plain(8, "e_driver", "tool", m);
}

Model Pliers() {
  // Flat: lying in the xy plane, thickness 0.012, symmetric about the x axis.
  const float t = 0.012f;
  Mesh m;
  // Jaws: a tapered nose.
  Polygon2 jaw = {{0.0f, -0.012f}, {0.07f, -0.004f}, {0.075f, 0.0f}, {0.07f, 0.004f}, {0.0f, 0.012f}};
  m.Append(Colored(ExtrudePolygon(jaw, {}, 0, t), kSteel, "jaw"));
  // Pivot disc.
  m.Append(Colored(ExtrudePolygon(CirclePolygon({0.f, 0.f}, 0.016f, 32), {}, 0, t), kSteel, "pivot"));
  // Two diverging handles with grips.
  for (int s : {-1, 1}) {
    Polygon2 arm = {{-0.005f, 0.f}, {-0.12f, s * 0.030f}, {-0.12f, s * 0.042f}, {-0.005f, s * 0.012f}};
    if (s < 0) std::reverse(arm.begin(), arm.end());
    m.Append(Colored(ExtrudePolygon(arm, {}, 0, t), Eigen::Vector3f(0.15f, 0.25f, 0.75f), "grip"));
  }
  Model out = Plain(9, "pliers", "tool", m);
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, t / 2)));
  return out;
}

Model Wrench() {
  const float t = 0.006f;
  Mesh m;
  // Shank.
  Polygon2 shank = {{-0.075f, -0.008f}, {0.075f, -0.008f}, {0.075f, 0.008f}, {-0.075f, 0.008f}};
  m.Append(ExtrudePolygon(shank, {}, 0, t));
  // Ring end with a 12-sided hole (polygon with a hole).
  m.Append(ExtrudePolygon(CirclePolygon({-0.085f, 0.f}, 0.018f, 48), {CirclePolygon({-0.085f, 0.f}, 0.010f, 12)}, 0, t));
  // Open end: a disc with a U slot (single polygon, concave).
  Polygon2 open;
  const Eigen::Vector2f c(0.09f, 0.f);
  const float ro = 0.02f, slot = 0.0065f;
  const float a0 = std::asin(slot / ro);
  const int n = 40;
  for (int i = 0; i <= n; ++i) {
    const float a = a0 + (2 * kPi - 2 * a0) * i / n;
    open.push_back(c + ro * Eigen::Vector2f(std::cos(a), std::sin(a)));
  }
  open.push_back(c + Eigen::Vector2f(-0.002f, -slot));
  open.push_back(c + Eigen::Vector2f(-0.002f, slot));
  m.Append(ExtrudePolygon(open, {}, 0, t));
  SetSingleColor(&m, Eigen::Vector3f(0.70f, 0.71f, 0.74f));
  Model out = Plain(10, "wrench", "tool", m);
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 0, t / 2)));
  return out;
}

Model Stapler() {
  Mesh m;
  const Eigen::Vector3f dark(0.1f, 0.1f, 0.11f), red(0.75f, 0.1f, 0.12f);
  m.Append(Colored(MakeBox(Eigen::Vector3f(0.16f, 0.04f, 0.012f)), dark, "base"), Pose(Eigen::Vector3f(0, 0, 0.006f)));
  m.Append(Colored(MakeBox(Eigen::Vector3f(0.15f, 0.034f, 0.02f)), red, "arm"),
           Pose(Eigen::Vector3f(0.003f, 0, 0.034f), RotY(0.06f)));
  m.Append(Colored(MakeBox(Eigen::Vector3f(0.03f, 0.03f, 0.02f)), dark, "hinge_block"), Pose(Eigen::Vector3f(-0.063f, 0, 0.02f)));
  m.Append(Colored(MakeCylinder(0.006f, 0.036f, 16), kSteel, "hinge"),
           Pose(Eigen::Vector3f(-0.07f, -0.018f, 0.028f), RotX(-kPi / 2)));
  return Plain(11, "stapler", "tool", m);
}

Model Block() {
  const Eigen::Vector3f size(0.08f, 0.05f, 0.03f);
  Model out = Plain(12, "block", "block", Colored(MakeBox(size), Eigen::Vector3f(0.95f, 0.75f, 0.1f), "block"));
  out.info.symmetries_discrete = BoxSymmetries(size.z());
  return out;
}

Model OpenBox() {
  // An open-top tray of cardboard: bottom and four walls.
  const float w = 0.12f, d = 0.09f, h = 0.06f, t = 0.004f;
  Mesh m;
  m.Append(MakeBox(Eigen::Vector3f(w, d, t)), Pose(Eigen::Vector3f(0, 0, t / 2)));
  m.Append(MakeBox(Eigen::Vector3f(t, d, h - t)), Pose(Eigen::Vector3f(w / 2 - t / 2, 0, t + (h - t) / 2)));
  m.Append(MakeBox(Eigen::Vector3f(t, d, h - t)), Pose(Eigen::Vector3f(-w / 2 + t / 2, 0, t + (h - t) / 2)));
  m.Append(MakeBox(Eigen::Vector3f(w - 2 * t, t, h - t)), Pose(Eigen::Vector3f(0, d / 2 - t / 2, t + (h - t) / 2)));
  m.Append(MakeBox(Eigen::Vector3f(w - 2 * t, t, h - t)), Pose(Eigen::Vector3f(0, -d / 2 + t / 2, t + (h - t) / 2)));
  SetSingleColor(&m, Eigen::Vector3f(0.72f, 0.55f, 0.36f));
  Model out = Plain(13, "box", "box", m);
  out.info.symmetries_discrete.push_back(HalfTurn(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()));
  return out;
}

Model WoodenPlank() {
  const Eigen::Vector3f size(0.30f, 0.06f, 0.02f);
  Model out = Plain(14, "wooden_plank", "block", Colored(MakeBox(size), Eigen::Vector3f(0.76f, 0.56f, 0.33f), "wood"));
  out.info.symmetries_discrete = BoxSymmetries(size.z());
  return out;
}

Model DiscWithHoles() {
  const float R = 0.06f, r = 0.02f, pitch = 0.04f, rb = 0.006f, t = 0.012f;
  const int nb = 6;
  std::vector<Polygon2> holes = {CirclePolygon({0.f, 0.f}, r, 48)};
  for (int k = 0; k < nb; ++k) {
    const float a = 2 * kPi * k / nb;
    holes.push_back(CirclePolygon(pitch * Eigen::Vector2f(std::cos(a), std::sin(a)), rb, 24));
  }
  // 96 outer segments, 48 inner and 24 per bolt hole keep the 6-fold symmetry exact.
  Mesh m = ExtrudePolygon(CirclePolygon({0.f, 0.f}, R, 96), holes, 0, t);
  SetSingleColor(&m, Eigen::Vector3f(0.55f, 0.56f, 0.6f));
  Model out = Plain(15, "disc_with_holes", "part", m);
  for (int k = 1; k < nb; ++k) out.info.symmetries_discrete.push_back(RotationAboutZ(2 * M_PI * k / nb));
  for (int k = 0; k < nb; ++k) {
    const double a = M_PI * k / nb;  // flip axes through bolt holes and between them
    out.info.symmetries_discrete.push_back(
        HalfTurn(Eigen::Vector3d(std::cos(a), std::sin(a), 0), Eigen::Vector3d(0, 0, t / 2)));
  }
  return out;
}

Model Bracket() {
  // L-shaped angle bracket: horizontal flange with two holes, vertical flange with two
  // holes, and a triangular gusset; 4 mm plate.
  const float t = 0.004f, len = 0.07f, width = 0.04f, height = 0.05f;
  Mesh m;
  // Horizontal flange in xy, from x = 0 to len, y in [-w/2, w/2], with chamfered corners.
  const float ch = 0.006f;
  Polygon2 flange = {{0.f, -width / 2}, {len - ch, -width / 2}, {len, -width / 2 + ch},
                     {len, width / 2 - ch}, {len - ch, width / 2}, {0.f, width / 2}};
  m.Append(ExtrudePolygon(flange, {CirclePolygon({0.035f, -0.01f}, 0.0035f, 20), CirclePolygon({0.055f, 0.01f}, 0.0035f, 20)}, 0, t));
  // Vertical flange: a polygon in (y, z) extruded along x over [0, t].
  Polygon2 vert = {{-width / 2, t}, {width / 2, t}, {width / 2, height - ch}, {width / 2 - ch, height},
                   {-width / 2 + ch, height}, {-width / 2, height - ch}};
  Mesh v = ExtrudePolygon(vert, {CirclePolygon({-0.01f, 0.032f}, 0.0035f, 20), CirclePolygon({0.01f, 0.032f}, 0.0035f, 20)}, 0, t);
  // Map (x, y, z) of the extrusion -> (z_e, x_e, y_e): the extrusion axis becomes +x.
  Eigen::Matrix3f perm;
  perm << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  m.Append(v, Pose(Eigen::Vector3f::Zero(), perm));
  // Gusset: triangle in (x, z) at y = 0, thickness t along y.
  Polygon2 gusset = {{t, t}, {0.03f, t}, {t, 0.03f}};
  Mesh g = ExtrudePolygon(gusset, {}, -t / 2, t / 2);
  Eigen::Matrix3f to_xz;
  to_xz << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // (x, y, z) -> (x, -z, y)
  m.Append(g, Pose(Eigen::Vector3f::Zero(), to_xz));
  SetSingleColor(&m, Eigen::Vector3f(0.35f, 0.37f, 0.40f));
  return Plain(16, "bracket", "part", m);
}

}  // namespace

Model BuiltinModel(int id, std::string name, std::string category, Mesh mesh) {
  Model m;
  m.id = id;
  m.name = std::move(name);
  m.category = std::move(category);
  m.source = "builtin";
  m.mesh = std::move(mesh);
  return m;
}

std::vector<Model> BuiltinModels() {
  std::vector<Model> models;
  const BoxRecipe boxes[] = {
      {1, "cereal_box", "CRUNCHOS", 0.19f, 0.065f, 0.25f, 101},
      {2, "cracker_box", "Biskit", 0.16f, 0.06f, 0.21f, 202},
      {3, "tea_box", "TEA TIME", 0.17f, 0.08f, 0.13f, 303},
      {4, "pasta_box", "Pasta Fina", 0.15f, 0.09f, 0.20f, 404},
  };
  for (const auto& b : boxes) models.push_back(GroceryBox(b));
  models.push_back(Can(5, "soup_can", "Zuppa", 505));
  models.push_back(Can(6, "bean_can", "BEANO", 606));
  models.push_back(Screwdriver());
  models.push_back(EDriver());
  models.push_back(Pliers());
  models.push_back(Wrench());
  models.push_back(Stapler());
  models.push_back(Block());
  models.push_back(OpenBox());
  models.push_back(WoodenPlank());
  models.push_back(DiscWithHoles());
  models.push_back(Bracket());
  // 17: the peach-flavoured look-alike of the tea box (3): same recipe, own flavour band.
  {
    const BoxRecipe tea = boxes[2];
    const BoxRecipe peach = {17, "tea_box_peach", tea.brand, tea.w, tea.d, tea.h, tea.seed};
    const FlavourVariant flavour = {"PEACH", cv::Scalar(255, 196, 128), cv::Scalar(120, 20, 30),
                                    cv::Scalar(240, 105, 55), 1717};
    models.push_back(GroceryBox(peach, &flavour));
  }
  for (Model& m : ShapeCatalogue()) models.push_back(std::move(m));  // paper 002: ids 18-49
  for (Model& m : ShareworkItems()) models.push_back(std::move(m));  // paper 004: ids 50-58
  for (Model& m : models) {
    std::vector<Eigen::Isometry3d> sd = std::move(m.info.symmetries_discrete);
    std::vector<ContinuousSymmetry> sc = std::move(m.info.symmetries_continuous);
    m.info = ComputeModelInfo(m.mesh);
    m.info.symmetries_discrete = std::move(sd);
    m.info.symmetries_continuous = std::move(sc);
  }
  return models;
}

}  // namespace testbed
