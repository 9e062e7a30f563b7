// Physics settling: objects rest on the table or on each other (lowest point within
// 2 mm of its support), do not interpenetrate (> 1 mm), and the result is a pure
// function of the inputs (byte-identical poses twice in a row).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/physics.h"
#include "scenes/props.h"
#include "tests/scenes/test_library.h"

namespace testbed {
namespace {

using scenes_test::BoxLibrary;

// World-space vertices of an instance.
std::vector<Eigen::Vector3d> WorldVertices(const ModelLibrary& lib, const ObjectInstance& inst) {
  std::vector<Eigen::Vector3d> v;
  for (const Eigen::Vector3f& p : lib.Get(inst.obj_id)->mesh.positions)
    v.push_back(inst.world_from_obj * p.cast<double>());
  return v;
}

// Points on every triangle of an instance, about 3 mm apart, world frame.
std::vector<Eigen::Vector3d> SurfaceSamples(const ModelLibrary& lib, const ObjectInstance& inst) {
  const Mesh& m = lib.Get(inst.obj_id)->mesh;
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3d a = inst.world_from_obj * m.positions[t[0]].cast<double>();
    const Eigen::Vector3d b = inst.world_from_obj * m.positions[t[1]].cast<double>();
    const Eigen::Vector3d c = inst.world_from_obj * m.positions[t[2]].cast<double>();
    const int n = 1 + static_cast<int>(std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()}) / 0.003);
    for (int i = 0; i <= n; ++i)
      for (int k = 0; k <= n - i; ++k) out.push_back(a + (b - a) * i / n + (c - a) * k / n);
  }
  return out;
}

// Signed distance of `p` to the box model `inst` (negative inside); the box library's
// meshes are their own convex hulls.
double BoxSignedDistance(const ModelLibrary& lib, const ObjectInstance& inst, const Eigen::Vector3d& p) {
  const ModelInfo& info = lib.Get(inst.obj_id)->info;
  const Eigen::Vector3d q = inst.world_from_obj.inverse() * p;
  const Eigen::Vector3d c = info.min + 0.5 * info.size, h = 0.5 * info.size;
  const Eigen::Vector3d d = (q - c).cwiseAbs() - h;
  return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
}

Scene DropScene(const ModelLibrary& lib, int n, std::uint64_t seed, double area) {
  Scene s;
  RandomStream rng(seed);
  for (int i = 0; i < n; ++i) {
    ObjectInstance inst;
    inst.obj_id = 1 + (i % 16);
    inst.world_from_obj.translation() = Eigen::Vector3d(rng.Uniform(-area, area), rng.Uniform(-area, area), 0);
    s.instances.push_back(inst);
  }
  return s;
}

void CheckSettled(const ModelLibrary& lib, const Scene& s, bool boxes, const std::string& what) {
  for (std::size_t i = 0; i < s.instances.size(); ++i) {
    const auto vi = WorldVertices(lib, s.instances[i]);
    double zmin = 1e9;
    Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    for (const auto& p : vi) {
      zmin = std::min(zmin, p.z());
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
    EXPECT_GE(zmin, -0.001) << what << " instance " << i << " sinks into the table";
    if (zmin > 0.002) {
      // Not on the table: some other object must reach up to its lowest point there.
      bool supported = false;
      for (std::size_t j = 0; j < s.instances.size() && !supported; ++j) {
        if (j == i) continue;
        for (const auto& p : SurfaceSamples(lib, s.instances[j])) {
          if (p.z() >= zmin - 0.002 && p.x() >= lo.x() && p.x() <= hi.x() &&
              p.y() >= lo.y() && p.y() <= hi.y()) {
            supported = true;
            break;
          }
        }
      }
      EXPECT_TRUE(supported) << what << " instance " << i << " floats at z = " << zmin;
    }
    if (!boxes) continue;
    for (std::size_t j = 0; j < s.instances.size(); ++j) {
      if (j == i) continue;
      for (const auto& p : vi) {
        const double d = BoxSignedDistance(lib, s.instances[j], p);
        EXPECT_GE(d, -0.001) << what << " vertex of " << i << " is " << -d * 1000 << " mm inside " << j;
      }
    }
  }
}

TEST(Physics, BoxesRestOnTableAndEachOtherWithoutOverlap) {
  const ModelLibrary lib = BoxLibrary();
  for (std::uint64_t seed : {1, 2, 3}) {
    Scene s = DropScene(lib, 12, seed, 0.12);
    SettleOptions opt;
    opt.seed = seed;
    const SettleReport r = SettleScene(s, lib, opt);
    EXPECT_TRUE(r.at_rest) << "seed " << seed << " steps " << r.steps;
    EXPECT_GE(r.min_contact_distance, -0.001) << "seed " << seed;
    CheckSettled(lib, s, true, "seed " + std::to_string(seed));
    std::printf("boxes seed %d: %d steps, min contact distance %.3f mm\n", static_cast<int>(seed),
                r.steps, r.min_contact_distance * 1000);
    // Some objects end up stacked (the drop area is small): the test covers both cases.
  }
}

TEST(Physics, BinKeepsObjectsInside) {
  const ModelLibrary lib = BoxLibrary();
  // Six boxes (up to 20 x 12 x 25 cm) fit in a 45 x 35 x 25 cm bin without piling
  // above its walls; dropped near the middle, they hit the walls on the way.
  Scene s = DropScene(lib, 6, 9, 0.08);
  SettleOptions opt;
  opt.seed = 9;
  opt.bin = true;
  opt.bin_size_x = 0.45;
  opt.bin_size_y = 0.35;
  opt.bin_height = 0.25;
  const SettleReport r = SettleScene(s, lib, opt);
  EXPECT_GE(r.min_contact_distance, -0.001);
  CheckSettled(lib, s, true, "bin");
  for (const ObjectInstance& inst : s.instances) {
    for (const auto& p : WorldVertices(lib, inst)) {
      if (p.z() > opt.bin_height) continue;  // may stick out above the walls
      EXPECT_LE(std::abs(p.x()), 0.225 + 0.002);
      EXPECT_LE(std::abs(p.y()), 0.175 + 0.002);
    }
  }
}

TEST(Physics, BuiltinModelsSettle) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  Scene s;
  RandomStream rng(5);
  for (int id : lib.Ids()) {
    if (id > 17) continue;  // the table-top catalogue 1-17 (paper 002's shapes 18-49: local_shape_dataset_test)
    ObjectInstance inst;
    inst.obj_id = id;
    inst.world_from_obj.translation() = Eigen::Vector3d(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.2, 0.2), 0);
    s.instances.push_back(inst);
  }
  SettleOptions opt;
  opt.seed = 5;
  const SettleReport r = SettleScene(s, lib, opt);
  EXPECT_TRUE(r.at_rest) << r.steps;
  EXPECT_GE(r.min_contact_distance, -0.001);
  CheckSettled(lib, s, false, "builtin");
  std::printf("builtin: %zu objects settled in %d steps (%.2f s simulated), %d contacts, "
              "min contact distance %.3f mm\n", s.instances.size(), r.steps, r.steps * opt.time_step,
              r.contacts, r.min_contact_distance * 1000);
}

TEST(Physics, DeterministicBytewise) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  for (std::uint64_t seed : {11, 12}) {
    Scene a = DropScene(lib, 10, seed, 0.15), b = a;
    SettleOptions opt;
    opt.seed = seed;
    SettleScene(a, lib, opt);
    SettleScene(b, lib, opt);
    ASSERT_EQ(a.instances.size(), b.instances.size());
    for (std::size_t i = 0; i < a.instances.size(); ++i) {
      EXPECT_EQ(0, std::memcmp(a.instances[i].world_from_obj.matrix().data(),
                               b.instances[i].world_from_obj.matrix().data(), 16 * sizeof(double)))
          << "seed " << seed << " instance " << i;
    }
    // A different seed gives different orientations.
    Scene c = DropScene(lib, 10, seed, 0.15);
    opt.seed = seed + 100;
    SettleScene(c, lib, opt);
    EXPECT_FALSE(c.instances[0].world_from_obj.isApprox(a.instances[0].world_from_obj, 1e-6));
  }
}

TEST(Physics, BadOptionsNameTheField) {
  SettleOptions opt;
  opt.time_step = -1;
  std::string error;
  EXPECT_FALSE(opt.IsValid(&error));
  EXPECT_NE(error.find("time_step"), std::string::npos);
}

TEST(Physics, DropPresetParsesAndGenerates) {
  ModelLibrary lib = ModelLibrary::Builtin();
  const std::string json = R"({"name": "drop_test", "generator": "tabletop",
    "objects": [1, 2, 5, 7, 8, 15], "num_objects": 6, "placement": "drop",
    "bin": {"size_x": 0.4, "size_y": 0.3, "height": 0.12},
    "physics": {"friction": 0.5, "steps": 3000},
    "camera": {"intrinsics": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5},
               "distance": 1.0, "elevation_deg": 60}})";
  const ScenePreset p = ParsePreset(json, "drop.json");
  EXPECT_TRUE(p.drop);
  EXPECT_TRUE(p.physics.bin);
  AddPropModels(p, &lib);  // the rendered bin walls (props_test.cc checks them)
  Scene a = GenerateScene(p, lib, 77);
  const Scene b = GenerateScene(p, lib, 77);
  EXPECT_TRUE(a == b);
  ASSERT_EQ(a.instances.size(), 7u);
  EXPECT_EQ(a.instances.back().obj_id, kBinPropId);
  a.instances.pop_back();  // the settled objects only
  CheckSettled(lib, a, false, "preset");
  // Not all upright: the drop randomises orientations.
  int tilted = 0;
  for (const ObjectInstance& inst : a.instances)
    if (inst.world_from_obj.linear()(2, 2) < 0.99) ++tilted;
  EXPECT_GT(tilted, 0);
  // Strict parsing.
  EXPECT_THROW(ParsePreset(std::string(json).replace(json.find("\"drop\","), 7, "\"fall\","), "x.json"),
               SceneError);
  const std::string no_drop = R"({"name": "x", "generator": "tabletop", "objects": [1], "num_objects": 1,
    "bin": {"size_x": 0.4, "size_y": 0.3, "height": 0.1},
    "camera": {"intrinsics": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5},
               "distance": 1.0, "elevation_deg": 60}})";
  try {
    ParsePreset(no_drop, "nodrop.json");
    ADD_FAILURE() << "bin without drop accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("/bin"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace testbed
