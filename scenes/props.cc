#include "scenes/props.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "models/procedural.h"
#include "core/random.h"

namespace testbed {
namespace {

Mesh Colored(Mesh m, const Eigen::Vector3f& color, const std::string& name) {
  SetSingleColor(&m, color);
  for (Material& mat : m.materials) mat.name = name;
  return m;
}

// An axis-aligned box from corner lo to corner hi (world), one colour.
Mesh BoxBetween(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, const Eigen::Vector3f& color,
                const std::string& name) {
  const Eigen::Vector3d size = hi - lo, centre = 0.5 * (lo + hi);
  Mesh box = Colored(MakeBox(size.cast<float>()), color, name);
  Mesh m;
  Eigen::Isometry3f at = Eigen::Isometry3f::Identity();
  at.translation() = centre.cast<float>();
  m.Append(box, at);
  return m;
}

// A poster: random rectangles, discs and bars on a light background (many corners for
// FAST, distinct per seed). size x size RGB.
std::shared_ptr<Texture> PosterTexture(std::uint64_t seed, int size) {
  RandomStream rng(HashKey({0x905Eull, seed}));
  auto t = std::make_shared<Texture>();
  t->width = t->height = size;
  t->rgb.assign(static_cast<std::size_t>(size) * size * 3, 0);
  const int bg = rng.UniformInt(200, 245);
  for (std::size_t i = 0; i < t->rgb.size(); ++i) t->rgb[i] = static_cast<std::uint8_t>(bg);
  auto put = [&](int x, int y, const std::uint8_t c[3]) {
    if (x < 0 || y < 0 || x >= size || y >= size) return;
    std::uint8_t* p = &t->rgb[(static_cast<std::size_t>(y) * size + x) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  };
  const int shapes = rng.UniformInt(25, 45);
  for (int s = 0; s < shapes; ++s) {
    const std::uint8_t c[3] = {static_cast<std::uint8_t>(rng.UniformInt(0, 255)),
                               static_cast<std::uint8_t>(rng.UniformInt(0, 255)),
                               static_cast<std::uint8_t>(rng.UniformInt(0, 255))};
    const int kind = rng.UniformInt(0, 2);
    const int cx = rng.UniformInt(0, size - 1), cy = rng.UniformInt(0, size - 1);
    const int r = rng.UniformInt(size / 40 + 1, size / 8 + 2);
    if (kind == 0) {  // rectangle
      const int w = rng.UniformInt(r / 2 + 1, 2 * r), h = rng.UniformInt(r / 2 + 1, 2 * r);
      for (int y = cy - h; y <= cy + h; ++y)
        for (int x = cx - w; x <= cx + w; ++x) put(x, y, c);
    } else if (kind == 1) {  // disc
      for (int y = cy - r; y <= cy + r; ++y)
        for (int x = cx - r; x <= cx + r; ++x)
          if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r) put(x, y, c);
    } else {  // triangle
      for (int y = 0; y <= 2 * r; ++y)
        for (int x = -y / 2; x <= y / 2; ++x) put(cx + x, cy - r + y, c);
    }
  }
  return t;
}

// A poster printed with a dead-leaves image (Matheron's model, the standard test texture
// of natural-image statistics, e.g. Cao, Guichard, Hornung 2010): opaque discs and squares
// of random colour with radii of density r^-3 (scale invariant), each new leaf behind the
// earlier ones, until the sheet is covered; then a [1 2 1]^2 binomial blur (the print's
// band limit, ~0.7 texel). size x size RGB. Paper 001's Table I pattern is a printed
// image with ~850 SIFT points per view, far more than PosterTexture's shapes give.
std::shared_ptr<Texture> DeadLeavesTexture(std::uint64_t seed, int size) {
  RandomStream rng(HashKey({0xDEADull, seed}));
  const double r_min = size / 128.0, r_max = size / 6.0;
  const double a = 1.0 / (r_min * r_min), b = 1.0 / (r_max * r_max);
  std::vector<float> rgb(static_cast<std::size_t>(size) * size * 3, 0.f);
  std::vector<char> covered(static_cast<std::size_t>(size) * size, 0);
  std::size_t left = covered.size();
  for (int leaf = 0; leaf < 200000 && left > covered.size() / 1000; ++leaf) {
    const double r = 1.0 / std::sqrt(a - rng.Uniform(0.0, 1.0) * (a - b));
    const double cx = rng.Uniform(-r, size + r), cy = rng.Uniform(-r, size + r);
    const bool disc = rng.UniformInt(0, 1) == 0;
    const float grey = static_cast<float>(rng.Uniform(0.25, 0.8));
    float c[3];
    for (float& ch : c) ch = std::clamp(grey + static_cast<float>(rng.Uniform(-0.15, 0.15)), 0.f, 1.f);
    const int x0 = std::max(0, static_cast<int>(std::floor(cx - r))), x1 = std::min(size - 1, static_cast<int>(std::ceil(cx + r)));
    const int y0 = std::max(0, static_cast<int>(std::floor(cy - r))), y1 = std::min(size - 1, static_cast<int>(std::ceil(cy + r)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * size + x;
        const double dx = x + 0.5 - cx, dy = y + 0.5 - cy;
        if (covered[i] || (disc ? dx * dx + dy * dy > r * r : std::max(std::abs(dx), std::abs(dy)) > r)) continue;
        covered[i] = 1;
        --left;
        for (int k = 0; k < 3; ++k) rgb[3 * i + k] = c[k];
      }
  }
  for (std::size_t i = 0; i < covered.size(); ++i)
    if (!covered[i]) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = 0.5f;
  // Binomial blur along x, then y (clamped borders).
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<float> out(rgb.size());
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x)
        for (int k = 0; k < 3; ++k) {
          auto at = [&](int xx, int yy) {
            xx = std::clamp(xx, 0, size - 1);
            yy = std::clamp(yy, 0, size - 1);
            return rgb[(static_cast<std::size_t>(yy) * size + xx) * 3 + k];
          };
          const int dx = pass == 0, dy = pass == 1;
          out[(static_cast<std::size_t>(y) * size + x) * 3 + k] =
              0.25f * at(x - dx, y - dy) + 0.5f * at(x, y) + 0.25f * at(x + dx, y + dy);
        }
    rgb.swap(out);
  }
  auto t = std::make_shared<Texture>();
  t->width = t->height = size;
  t->rgb.resize(rgb.size());
  for (std::size_t i = 0; i < rgb.size(); ++i) t->rgb[i] = static_cast<std::uint8_t>(std::lround(255.f * rgb[i]));
  return t;
}

Mesh PosterMesh(const PlacesOptions& o, const PlaceGeometry& pl, int place) {
  // A 1 cm board; its face towards the corridor shows the whole poster upright.
  const float th = 0.01f;
  // In the board frame: x = along, y = -normal (so the -y face faces the corridor), z up.
  std::array<Eigen::Vector4f, 6> uv;
  uv.fill(Eigen::Vector4f(0.f, 0.f, 0.01f, 0.01f));
  uv[3] = Eigen::Vector4f(0.f, 0.f, 1.f, 1.f);  // -y face
  Mesh board = MakeBox(Eigen::Vector3f(static_cast<float>(o.poster_width), th,
                                       static_cast<float>(o.poster_height)),
                       &uv);
  for (Material& m : board.materials) {
    m.name = "poster_" + std::to_string(place);
    m.base_color = Eigen::Vector3f(1, 1, 1);
    const std::uint64_t poster_seed = HashKey({o.layout_seed, static_cast<std::uint64_t>(place)});
    m.texture = o.poster_texture == "dead_leaves" ? DeadLeavesTexture(poster_seed, o.poster_texture_px)
                                                  : PosterTexture(poster_seed, 256);
  }
  Eigen::Matrix3f R;
  R.col(0) = pl.along.cast<float>();
  R.col(1) = (-pl.normal).cast<float>();
  R.col(2) = Eigen::Vector3f::UnitZ();
  Eigen::Isometry3f at = Eigen::Isometry3f::Identity();
  at.linear() = R;
  at.translation() = (pl.poster_centre + 0.5 * th * pl.normal).cast<float>();
  Mesh m;
  m.Append(board, at);
  return m;
}

Mesh CorridorShellMesh(const PlacesOptions& o, const CorridorGeometry& g) {
  const double hl = 0.5 * o.length, hw = 0.5 * o.width, H = o.height, t = 0.1;
  Mesh m;
  const Eigen::Vector3f wall = o.wall_color;
  m.Append(BoxBetween({-hl - t, hw, 0}, {hl + t, hw + t, H}, wall, "wall"));
  m.Append(BoxBetween({-hl - t, -hw - t, 0}, {hl + t, -hw, H}, wall, "wall"));
  m.Append(BoxBetween({hl, -hw, 0}, {hl + t, hw, H}, wall * 0.9f, "end_wall"));
  m.Append(BoxBetween({-hl - t, -hw, 0}, {-hl, hw, H}, wall * 0.9f, "end_wall"));
  m.Append(BoxBetween({-hl - t, -hw - t, H}, {hl + t, hw + t, H + t}, Eigen::Vector3f(0.9f, 0.9f, 0.88f), "ceiling"));
  // Skirting boards (a horizontal edge along both walls).
  for (double side : {-1.0, 1.0}) {
    const double y0 = side * hw, y1 = side * (hw - 0.015);
    m.Append(BoxBetween({-hl, std::min(y0, y1), 0}, {hl, std::max(y0, y1), 0.1},
                        Eigen::Vector3f(0.35f, 0.3f, 0.25f), "skirting"));
  }
  // Ceiling lamps: light panels every 2.5 m.
  for (double x = -hl + 1.25; x < hl; x += 2.5) {
    m.Append(BoxBetween({x - 0.6, -0.15, H - 0.03}, {x + 0.6, 0.15, H}, Eigen::Vector3f(0.98f, 0.98f, 0.95f), "lamp"));
  }
  // Doors: recessed dark panels with a frame, evenly spread per wall, away from posters.
  RandomStream rng(HashKey({o.layout_seed, 0xD00Bull}));
  for (int side = 0; side < 2; ++side) {
    const double s = side ? 1.0 : -1.0;
    for (int d = 0; d < o.doors; ++d) {
      const double x = -hl + (d + 0.5 + rng.Uniform(-0.2, 0.2)) * o.length / o.doors;
      bool clash = false;
      for (const PlaceGeometry& p : g.places) {
        clash |= std::abs(p.poster_centre.x() - x) < 0.5 * o.poster_width + 0.6 &&
                 p.normal.y() * s < 0;
      }
      if (clash) continue;
      const Eigen::Vector3f wood(static_cast<float>(rng.Uniform(0.3, 0.5)), static_cast<float>(rng.Uniform(0.2, 0.3)),
                                 static_cast<float>(rng.Uniform(0.12, 0.2)));
      const double w0 = s * hw, w1 = s * (hw - 0.02);
      m.Append(BoxBetween({x - 0.5, std::min(w0, w1), 0}, {x + 0.5, std::max(w0, w1), 2.15},
                          Eigen::Vector3f(0.6f, 0.6f, 0.62f), "door_frame"));
      const double d1 = s * (hw - 0.03);
      m.Append(BoxBetween({x - 0.45, std::min(w1, d1), 0}, {x + 0.45, std::max(w1, d1), 2.05}, wood, "door"));
      const double h0 = s * (hw - 0.03), h1 = s * (hw - 0.08);
      m.Append(BoxBetween({x + 0.3, std::min(h0, h1), 1.0}, {x + 0.4, std::max(h0, h1), 1.04},
                          Eigen::Vector3f(0.8f, 0.8f, 0.8f), "handle"));
    }
  }
  // Cabinets (furniture-like boxes) with a darker top.
  for (std::size_t c = 0; c < g.cabinet_tops.size(); ++c) {
    const Eigen::Vector3d top = g.cabinet_tops[c];
    const Eigen::Vector2d h = g.cabinet_half_sizes[c];
    const Eigen::Vector3f body(static_cast<float>(rng.Uniform(0.4, 0.8)), static_cast<float>(rng.Uniform(0.4, 0.8)),
                               static_cast<float>(rng.Uniform(0.4, 0.8)));
    m.Append(BoxBetween({top.x() - h.x(), top.y() - h.y(), 0}, {top.x() + h.x(), top.y() + h.y(), top.z() - 0.02},
                        body, "cabinet"));
    m.Append(BoxBetween({top.x() - h.x() - 0.01, top.y() - h.y() - 0.01, top.z() - 0.02},
                        {top.x() + h.x() + 0.01, top.y() + h.y() + 0.01, top.z()}, body * 0.5f, "cabinet_top"));
  }
  return m;
}

Mesh FloorMesh(const FloorOptions& f, const SupportPlane& table) {
  Mesh m = BoxBetween({-0.5 * f.size_x, -0.5 * f.size_y, f.z - 0.05}, {0.5 * f.size_x, 0.5 * f.size_y, f.z},
                      f.color, "floor");
  if (table.enabled) {
    const double hx = 0.5 * table.size_x - 0.05, hy = 0.5 * table.size_y - 0.05;
    for (double sx : {-1.0, 1.0}) {
      for (double sy : {-1.0, 1.0}) {
        m.Append(BoxBetween({sx * hx - 0.025, sy * hy - 0.025, f.z}, {sx * hx + 0.025, sy * hy + 0.025, -0.002},
                            Eigen::Vector3f(0.3f, 0.3f, 0.32f), "table_leg"));
      }
    }
  }
  return m;
}

Model MakeProp(int id, const std::string& name, Mesh mesh) {
  bool textured = false;
  for (const Material& mat : mesh.materials) textured |= static_cast<bool>(mat.texture);
  Model m = BuiltinModel(id, name, "prop", std::move(mesh));
  m.textured = textured;
  m.info = ComputeModelInfo(m.mesh);
  return m;
}

}  // namespace

Mesh BinWallsMesh(const SettleOptions& b) {
  const double hx = 0.5 * b.bin_size_x, hy = 0.5 * b.bin_size_y, t = b.bin_wall_thickness,
               h = b.bin_height;
  const Eigen::Vector3f c(0.5f, 0.5f, 0.5f);
  Mesh m;
  m.Append(BoxBetween({hx, -hy - t, 0}, {hx + t, hy + t, h}, c, "bin_wall"));
  m.Append(BoxBetween({-hx - t, -hy - t, 0}, {-hx, hy + t, h}, c, "bin_wall"));
  m.Append(BoxBetween({-hx, hy, 0}, {hx, hy + t, h}, c, "bin_wall"));
  m.Append(BoxBetween({-hx, -hy - t, 0}, {hx, -hy, h}, c, "bin_wall"));
  return m;
}

Mesh PersonMesh(double height, double phase) {
  const double s = height / 1.75;  // proportions of a 1.75 m adult
  const double swing = 25.0 * M_PI / 180.0 * std::sin(2 * M_PI * phase);
  const Eigen::Vector3f skin(0.85f, 0.67f, 0.55f), shirt(0.15f, 0.35f, 0.7f), trousers(0.2f, 0.2f, 0.25f),
      shoes(0.08f, 0.08f, 0.08f), hair(0.2f, 0.13f, 0.08f);
  Mesh m;
  auto part = [&](Mesh p, const Eigen::Vector3f& color, const std::string& name, const Eigen::Isometry3d& at) {
    m.Append(Colored(std::move(p), color, name), at.cast<float>());
  };
  auto limb = [&](double radius, double length, const Eigen::Vector3f& color, const std::string& name,
                  const Eigen::Vector3d& joint, double angle) {
    // A cylinder hanging from `joint`, swung by `angle` about y (forward is +x).
    Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
    at.translation() = joint;
    at.linear() = Eigen::AngleAxisd(M_PI + angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
    part(MakeCylinder(static_cast<float>(radius), static_cast<float>(length), 12), color, name, at);
  };
  const double hip = 0.9 * s, shoulder = 1.42 * s;
  for (int side = -1; side <= 1; side += 2) {
    const double a = side * swing;
    limb(0.07 * s, 0.86 * s, trousers, "leg", {0, side * 0.1 * s, hip}, a);
    // Shoe at the foot end of the leg.
    Eigen::Isometry3d foot = Eigen::Isometry3d::Identity();
    foot.translation() = Eigen::Vector3d(0, side * 0.1 * s, hip) +
                         Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(0.05 * s, 0, -0.86 * s);
    foot.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
    part(MakeBox(Eigen::Vector3f(0.26f, 0.1f, 0.07f) * static_cast<float>(s)), shoes, "shoe", foot);
    limb(0.045 * s, 0.62 * s, side < 0 ? shirt : shirt * 0.9f, "arm", {0, side * 0.24 * s, shoulder}, -a);
    Eigen::Isometry3d hand = Eigen::Isometry3d::Identity();
    hand.translation() = Eigen::Vector3d(0, side * 0.24 * s, shoulder) +
                         Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(0, 0, -0.66 * s);
    part(MakeBox(Eigen::Vector3f(0.08f, 0.06f, 0.1f) * static_cast<float>(s)), skin, "hand", hand);
  }
  Eigen::Isometry3d at = Eigen::Isometry3d::Identity();
  at.translation() = Eigen::Vector3d(0, 0, 0.5 * (hip + 1.48 * s) - 0.02 * s);
  part(MakeBox(Eigen::Vector3f(0.24f, 0.4f, 0.62f) * static_cast<float>(s)), shirt, "torso", at);
  at.translation() = Eigen::Vector3d(0, 0, 1.48 * s);
  part(MakeCylinder(static_cast<float>(0.05 * s), static_cast<float>(0.08 * s), 12), skin, "neck", at);
  at.translation() = Eigen::Vector3d(0, 0, 1.55 * s);
  part(MakeCylinder(static_cast<float>(0.1 * s), static_cast<float>(0.2 * s), 16), skin, "head", at);
  at.translation() = Eigen::Vector3d(-0.01 * s, 0, 1.72 * s);
  part(MakeCylinder(static_cast<float>(0.105 * s), static_cast<float>(0.035 * s), 16), hair, "hair", at);
  return m;
}

CorridorGeometry CorridorLayout(const PlacesOptions& o) {
  CorridorGeometry g;
  const double hl = 0.5 * o.length, hw = 0.5 * o.width;
  RandomStream rng(HashKey({o.layout_seed, 0x91ACull}));
  const double pitch = o.length / std::max(1, o.places);
  for (int p = 0; p < o.places; ++p) {
    PlaceGeometry pl;
    const double side = p % 2 ? 1.0 : -1.0;  // wall y = side * hw
    const double jitter = 0.25 * pitch * rng.Uniform(-1, 1);
    pl.poster_centre = Eigen::Vector3d(-hl + (p + 0.5) * pitch + jitter, side * hw,
                                       o.poster_centre_z + rng.Uniform(-0.1, 0.1));
    pl.normal = Eigen::Vector3d(0, -side, 0);
    pl.along = Eigen::Vector3d::UnitZ().cross(pl.normal);  // so normal x along = z
    g.places.push_back(pl);
  }
  // Cabinets against the walls, between posters (they stand below the posters' height).
  for (int c = 0; c < o.cabinets; ++c) {
    const double side = c % 2 ? -1.0 : 1.0;
    const Eigen::Vector2d half(rng.Uniform(0.3, 0.5), rng.Uniform(0.18, 0.25));
    const double x = -hl + (c + 0.5) * o.length / std::max(1, o.cabinets) + rng.Uniform(-0.3, 0.3);
    const double z = rng.Uniform(0.75, 1.0);
    g.cabinet_tops.emplace_back(std::clamp(x, -hl + half.x(), hl - half.x()), side * (hw - half.y() - 0.02), z);
    g.cabinet_half_sizes.push_back(half);
  }
  return g;
}

std::vector<Model> PropModels(const ScenePreset& p) {
  std::vector<Model> out;
  if (p.drop && p.physics.bin && p.bin_visible) {
    Mesh m = BinWallsMesh(p.physics);
    SetSingleColor(&m, p.bin_color);
    out.push_back(MakeProp(kBinPropId, "prop_bin_walls", std::move(m)));
  }
  if (p.generator == "places") {
    const CorridorGeometry g = CorridorLayout(p.places);
    out.push_back(MakeProp(kCorridorPropId, "prop_corridor", CorridorShellMesh(p.places, g)));
    for (int k = 0; k < static_cast<int>(g.places.size()); ++k) {
      out.push_back(MakeProp(kFirstPosterPropId + k, "prop_poster_" + std::to_string(k),
                             PosterMesh(p.places, g.places[k], k)));
    }
  }
  if (p.floor.enabled) out.push_back(MakeProp(kFloorPropId, "prop_floor", FloorMesh(p.floor, p.support)));
  if (p.person.enabled) {
    for (int k = 0; k < kPersonPhases; ++k) {
      out.push_back(MakeProp(kFirstPersonPropId + k, "prop_person_phase_" + std::to_string(k),
                             PersonMesh(p.person.height, static_cast<double>(k) / kPersonPhases)));
    }
  }
  std::sort(out.begin(), out.end(), [](const Model& a, const Model& b) { return a.id < b.id; });
  return out;
}

std::vector<int> PropIds(const ScenePreset& p) {
  // The same conditions as PropModels, without building meshes.
  std::vector<int> ids;
  if (p.drop && p.physics.bin && p.bin_visible) ids.push_back(kBinPropId);
  if (p.generator == "places") ids.push_back(kCorridorPropId);
  if (p.floor.enabled) ids.push_back(kFloorPropId);
  if (p.person.enabled) {
    for (int k = 0; k < kPersonPhases; ++k) ids.push_back(kFirstPersonPropId + k);
  }
  if (p.generator == "places") {
    for (int k = 0; k < p.places.places; ++k) ids.push_back(kFirstPosterPropId + k);
  }
  return ids;
}

void AddPropModels(const ScenePreset& preset, ModelLibrary* library) {
  for (Model& m : PropModels(preset)) {
    if (!library->Contains(m.id)) library->Add(std::move(m));
  }
}

}  // namespace testbed
