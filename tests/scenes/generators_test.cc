// Presets (strict JSON), the tabletop generator (deterministic, no overlaps, on the
// support) and view samplers.
#include "scenes/generators.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "scenes/scene_io.h"
#include "preset_errors.h"
#include "test_library.h"
#include "tests/test_paths.h"

namespace testbed {
namespace {

using nlohmann::json;
using scenes_test::ExpectPresetError;
using scenes_test::PresetError;

std::filesystem::path PresetPath(const std::string& name) {
  return std::filesystem::path(TESTBED_SOURCE_DIR) / "assets" / "scenes" / (name + ".json");
}

json BasePreset() {
  return json::parse(R"({
    "name": "test_preset",
    "generator": "tabletop",
    "objects": [1, 2, 3, 4, 5, 6, 7, 8],
    "num_objects": {"min": 3, "max": 6},
    "distractors": [9, 10, 11],
    "num_distractors": {"min": 0, "max": 2},
    "support": {"size_x": 1.0, "size_y": 0.7, "texture": "checker"},
    "placement_area": {"size_x": 0.8, "size_y": 0.6},
    "min_gap": 0.01,
    "lights": {"count": {"min": 1, "max": 3}, "intensity": {"min": 0.2, "max": 0.9}},
    "ambient": {"min": 0.1, "max": 0.4},
    "background": {"min": [0, 0, 0], "max": [1, 1, 1]},
    "camera": {
      "intrinsics": {"width": 640, "height": 480, "fx": 525, "fy": 525, "cx": 319.5, "cy": 239.5},
      "distance": {"min": 0.9, "max": 1.1},
      "elevation_deg": {"min": 45, "max": 70}
    },
    "frames_per_scene": 3
  })");
}

// Issue 19 item 7 and item 6: sizes a small file could blow up are bounded at parse time
// (documented in assets/scenes/README.md), and texture kinds are checked there, not at
// the scene that first draws one.
TEST(Preset, SizesAndTextureKindsAreBoundedAtParse) {
  const json base = BasePreset();
  json j = base;
  j["frames_per_scene"] = 1000000000;
  ExpectPresetError(j, "/frames_per_scene", "must be in [1, 10000], got 1000000000");
  j = base;
  j.erase("frames_per_scene");
  j["rig"] = {{"type", "view_sphere"}, {"views", 100000000}};
  ExpectPresetError(j, "/rig/views", "must be in [1, 100000], got 100000000");
  j = base;
  j["camera"]["intrinsics"]["width"] = 100000;
  ExpectPresetError(j, "/camera/intrinsics/width",
                    "must be <= 16384 pixels (the image size limit), got 100000");
  j = base;
  j["camera"]["intrinsics"]["width"] = 16384;
  j["camera"]["intrinsics"]["height"] = 16384;
  ExpectPresetError(j, "/camera/intrinsics/height", "16384 x 16384");
  j = base;
  j["support"]["texture"] = "zzz";
  ExpectPresetError(j, "/support/texture", "unknown texture kind \"zzz\"");
  j = base;
  j["support_textures"] = {"wood", "zzz"};
  ExpectPresetError(j, "/support_textures/1", "unknown texture kind \"zzz\"");
  j = base;
  j["support_textures"] = {"wood", "textures/oak.png"};  // an image path is not a kind
  EXPECT_NO_THROW(ParsePreset(j.dump(), "p.json"));
}

TEST(Preset, ShippedTabletopBasic) {
  const ScenePreset p = LoadPreset(PresetPath("tabletop_basic"));
  EXPECT_EQ(p.name, "tabletop_basic");
  EXPECT_EQ(p.objects, (std::vector<int>{1, 2, 3, 5, 7, 10, 12, 15}));
  EXPECT_EQ(p.camera.intrinsics.width, 640);
  EXPECT_EQ(p.camera.intrinsics.height, 480);
  EXPECT_EQ(p.camera.intrinsics.fx, 525);
  EXPECT_EQ(p.camera.intrinsics.cy, 239.5);
  EXPECT_EQ(p.camera.view.distance.min, 0.9);
  EXPECT_EQ(p.camera.view.distance.max, 1.1);
  EXPECT_EQ(p.camera.view.elevation_deg.min, 45);
  EXPECT_EQ(p.camera.view.elevation_deg.max, 70);
  EXPECT_EQ(p.support.texture, "wood");
  EXPECT_EQ(p.source, PresetPath("tabletop_basic").string());
}

TEST(Preset, FindByNameOrPath) {
  const ScenePreset by_name = FindPreset("tabletop_basic");
  EXPECT_EQ(by_name.name, "tabletop_basic");
  const ScenePreset by_path = FindPreset(PresetPath("tabletop_basic").string());
  EXPECT_EQ(by_path.objects, by_name.objects);
  try {
    FindPreset("no_such_preset");
    FAIL() << "unknown preset accepted";
  } catch (const SceneError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("no_such_preset"), std::string::npos) << msg;
    EXPECT_NE(msg.find("tabletop_basic"), std::string::npos) << msg;  // lists the available
  }
  EXPECT_THROW(FindPreset("/nonexistent/dir/p.json"), SceneError);
}

TEST(Preset, RangesAcceptNumbersAndObjects) {
  json j = BasePreset();
  j["num_objects"] = 4;
  j["ambient"] = 0.25;
  const ScenePreset p = ParsePreset(j.dump(), "p.json");
  EXPECT_EQ(p.num_objects.min, 4);
  EXPECT_EQ(p.num_objects.max, 4);
  EXPECT_EQ(p.ambient.min, 0.25);
  EXPECT_TRUE(p.random_lights);
  EXPECT_EQ(p.light_randomization.count.max, 3);
  EXPECT_EQ(p.frames_per_scene, 3);
  EXPECT_EQ(p.placement_size_x, 0.8);
}

TEST(Preset, BadInputNamesFileAndPath) {
  const json base = BasePreset();
  json j = base;
  j["colour"] = 1;
  ExpectPresetError(j, "/colour", "unknown key");
  j = base;
  j["camera"]["fov"] = 60;
  ExpectPresetError(j, "/camera/fov", "unknown key");
  j = base;
  j["generator"] = "bin";
  ExpectPresetError(j, "/generator", "unknown generator");
  j = base;
  j["num_objects"]["max"] = 9;
  ExpectPresetError(j, "/num_objects/max", "must be <= 8");
  j = base;
  j["num_objects"] = {{"min", 5}, {"max", 4}};
  ExpectPresetError(j, "/num_objects/max", "must be >= min");
  j = base;
  j["camera"]["elevation_deg"]["max"] = 95;
  ExpectPresetError(j, "/camera/elevation_deg/max", "must be <= 90");
  j = base;
  j["camera"]["distance"] = -1;
  ExpectPresetError(j, "/camera/distance", "must be > 0");
  j = base;
  j["camera"]["intrinsics"]["width"] = -640;
  ExpectPresetError(j, "/camera/intrinsics/width", "must be > 0, got -640");
  j = base;
  j["camera"].erase("distance");
  ExpectPresetError(j, "/camera/distance", "required");
  j = base;
  j.erase("objects");
  ExpectPresetError(j, "/objects", "required");
  j = base;
  j["objects"] = {1, 2, 2};
  ExpectPresetError(j, "/objects/2", "duplicate");
  j = base;
  j["objects"] = {1, "two"};
  ExpectPresetError(j, "/objects/1", "must be an integer");
  j = base;
  j["distractors"] = {9, 3};
  ExpectPresetError(j, "/distractors/1", "also listed");
  j = base;
  j["placement_area"]["size_x"] = 2.0;
  ExpectPresetError(j, "/placement_area/size_x", "support size_x");
  j = base;
  j["frames_per_scene"] = 0;
  ExpectPresetError(j, "/frames_per_scene", "must be in [1, 10000], got 0");
  j = base;
  j["lights"] = {{"count", 2}, {"colour", 1}};
  ExpectPresetError(j, "/lights/colour", "unknown key");
  try {
    ParsePreset("{\"name\": \"x\",\n\"objects\": [1 2]}", "p.json");
    FAIL() << "malformed JSON accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(std::string(e.what()).rfind("p.json:2:", 0), 0u) << e.what();
  }
}

// Checks the layout properties of a generated scene.
void CheckLayout(const Scene& s, const ScenePreset& p, const ModelLibrary& lib) {
  std::vector<Footprint> fps;
  std::set<int> ids;
  for (const ObjectInstance& inst : s.instances) {
    ASSERT_TRUE(ids.insert(inst.obj_id).second) << "id placed twice: " << inst.obj_id;
    const bool listed_target =
        std::count(p.objects.begin(), p.objects.end(), inst.obj_id) > 0;
    const bool listed_distractor =
        std::count(p.distractors.begin(), p.distractors.end(), inst.obj_id) > 0;
    ASSERT_TRUE(inst.is_target ? listed_target : listed_distractor) << inst.obj_id;
    const ModelInfo& info = lib.Get(inst.obj_id)->info;
    const Eigen::Isometry3d& T = inst.world_from_obj;
    // Upright with a yaw, resting on z = 0.
    ASSERT_LT((T.linear().col(2) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
    ASSERT_NEAR(T.translation().z() + info.min.z(), 0.0, 1e-12);
    const Footprint f = FootprintOf(info, T, 0);
    for (const Eigen::Vector2d& c : f.corners) {
      ASSERT_LE(std::abs(c.x()), 0.5 * p.placement_size_x + 1e-12);
      ASSERT_LE(std::abs(c.y()), 0.5 * p.placement_size_y + 1e-12);
      ASSERT_LE(std::abs(c.x()), 0.5 * s.support.size_x + 1e-12);  // on the table
      ASSERT_LE(std::abs(c.y()), 0.5 * s.support.size_y + 1e-12);
    }
    // Footprints grown by a bit less than min_gap / 2 must be disjoint.
    const Footprint g = FootprintOf(info, T, 0.5 * p.min_gap - 1e-9);
    for (const Footprint& other : fps) ASSERT_FALSE(FootprintsOverlap(g, other));
    fps.push_back(g);
  }
}

// grid_separation: parsed strictly; every pair of footprints keeps a whole empty cell of
// the fixed grid between them (checked on a finer sampling of the footprints than the
// generator's own cell test), and without it the same preset places items closer.
TEST(Generator, GridSeparationKeepsAnEmptyCellBetweenItems) {
  json j = BasePreset();
  j["min_gap"] = 0.0;
  j["num_objects"] = 4;
  j["max_tries"] = 2000;
  j["grid_separation"] = {{"cell", 0.1}, {"origin", {0.05, 0.0}}};
  ExpectPresetError([&] { json k = j; k["grid_separation"]["cell"] = 0; return k; }(), "/grid_separation/cell",
                    "must be > 0");
  ExpectPresetError([&] { json k = j; k["grid_separation"]["empty_cells"] = 0; return k; }(),
                    "/grid_separation/empty_cells", "must be in [1, 100]");
  ExpectPresetError([&] { json k = j; k["grid_separation"]["origin"] = {1.0}; return k; }(), "/grid_separation/origin",
                    "");
  ExpectPresetError([&] { json k = j; k["grid_separation"]["size"] = 1; return k; }(), "/grid_separation/size",
                    "unknown key (allowed: cell, origin, empty_cells)");
  ExpectPresetError([&] { json k = j; k["placement"] = "drop"; return k; }(), "/grid_separation", "upright");
  const ScenePreset p = ParsePreset(j.dump(), "p.json");
  ASSERT_TRUE(p.grid_separation.Enabled());
  EXPECT_EQ(p.grid_separation.empty_cells, 1);
  json off = j;
  off.erase("grid_separation");
  const ScenePreset q = ParsePreset(off.dump(), "p.json");
  const ModelLibrary lib = scenes_test::BoxLibrary();
  // The cells a footprint covers, from points sampled every 2 mm over it.
  const auto cells_of = [&](const ObjectInstance& inst) {
    const ModelInfo& info = lib.Get(inst.obj_id)->info;
    std::set<std::pair<int, int>> cells;
    for (double u = 0; u <= 1.0; u += 0.002 / info.size.x())
      for (double v = 0; v <= 1.0; v += 0.002 / info.size.y()) {
        const Eigen::Vector3d local(info.min.x() + u * info.size.x(), info.min.y() + v * info.size.y(), 0);
        const Eigen::Vector3d w = inst.world_from_obj * local;
        cells.insert({static_cast<int>(std::floor((w.x() - 0.05) / 0.1)), static_cast<int>(std::floor(w.y() / 0.1))});
      }
    return cells;
  };
  const auto min_cell_distance = [&](const Scene& s) {
    int best = 1000;
    for (std::size_t a = 0; a < s.instances.size(); ++a)
      for (std::size_t b = a + 1; b < s.instances.size(); ++b)
        for (const auto& ca : cells_of(s.instances[a]))
          for (const auto& cb : cells_of(s.instances[b]))
            best = std::min(best, std::max(std::abs(ca.first - cb.first), std::abs(ca.second - cb.second)));
    return best;
  };
  int placed = 0, closer_without = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const Scene s = GenerateScene(p, lib, seed);
    placed += static_cast<int>(s.instances.size());
    if (s.instances.size() >= 2) EXPECT_GE(min_cell_distance(s), 2) << "seed " << seed;
    if (min_cell_distance(GenerateScene(q, lib, seed)) < 2) ++closer_without;
  }
  EXPECT_GE(placed, 30) << "items left out";
  EXPECT_GE(closer_without, 3) << "without the rule items touch neighbouring cells";
}

TEST(Generator, DeterministicForASeedDifferentForAnother) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  const ScenePreset p = ParsePreset(BasePreset().dump(), "p.json");
  for (std::uint64_t seed : {0ull, 1ull, 77ull, 0xFFFFFFFFFFFFull}) {
    const Scene a = GenerateScene(p, lib, seed);
    const Scene b = GenerateScene(p, lib, seed);
    EXPECT_TRUE(a == b) << seed;
    EXPECT_EQ(SceneToJson(a), SceneToJson(b));
    const Scene c = GenerateScene(p, lib, seed + 1);
    EXPECT_FALSE(a == c) << seed;
    EXPECT_NE(a.instances.front().world_from_obj.translation(),
              c.instances.front().world_from_obj.translation());
    EXPECT_NE(a.cameras[0].world_from_cam.translation(), c.cameras[0].world_from_cam.translation());
  }
}

TEST(Generator, LayoutsDoNotOverlapAndStayOnTheSupport) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  const ScenePreset p = ParsePreset(BasePreset().dump(), "p.json");
  int total = 0, distractors = 0;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    std::vector<std::string> warnings;
    const Scene s = GenerateScene(p, lib, SceneSeed(5, seed), &warnings);
    std::string err;
    ASSERT_TRUE(s.IsValid(&err)) << err;
    CheckLayout(s, p, lib);
    int targets = 0;
    for (const ObjectInstance& i : s.instances) targets += i.is_target;
    distractors += static_cast<int>(s.instances.size()) - targets;
    // Uncrowded preset: every drawn object fits.
    EXPECT_TRUE(warnings.empty()) << warnings.front();
    EXPECT_GE(targets, p.num_objects.min);
    EXPECT_LE(targets, p.num_objects.max);
    total += static_cast<int>(s.instances.size());
    // Scene JSON round trip of generated scenes.
    ASSERT_TRUE(ParseScene(SceneToJson(s), "gen.json") == s);
  }
  EXPECT_GT(distractors, 0);
  EXPECT_GT(total, 200 * 3);
}

TEST(Generator, CrowdedTableFailsSoftly) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  json j = BasePreset();
  j["num_objects"] = 8;
  j["placement_area"] = {{"size_x", 0.25}, {"size_y", 0.25}};
  j["max_tries"] = 50;
  const ScenePreset p = ParsePreset(j.dump(), "p.json");
  int warned = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    std::vector<std::string> warnings;
    const Scene s = GenerateScene(p, lib, seed, &warnings);
    CheckLayout(s, p, lib);
    int targets = 0;
    for (const ObjectInstance& i : s.instances) targets += i.is_target;
    EXPECT_GE(targets + static_cast<int>(warnings.size()), 8);
    warned += !warnings.empty();
    for (const std::string& w : warnings) EXPECT_NE(w.find("did not fit"), std::string::npos);
  }
  EXPECT_GT(warned, 0);
}

TEST(Generator, CamerasFollowThePreset) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  json j = BasePreset();
  j["camera"]["azimuth_deg"] = {{"min", 10}, {"max", 80}};
  const ScenePreset p = ParsePreset(j.dump(), "p.json");
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const Scene s = GenerateScene(p, lib, seed);
    ASSERT_EQ(s.cameras.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      const CameraSpec& c = s.cameras[k];
      EXPECT_EQ(c.name, "view" + std::to_string(k));
      EXPECT_TRUE(c.intrinsics == p.camera.intrinsics);
      const Eigen::Vector3d eye = c.world_from_cam.translation();
      const double d = eye.norm();  // no jitter: target is the origin
      EXPECT_GE(d, 0.9 - 1e-12);
      EXPECT_LE(d, 1.1 + 1e-12);
      const double el = std::asin(eye.z() / d) * 180 / M_PI;
      EXPECT_GE(el, 45 - 1e-9);
      EXPECT_LE(el, 70 + 1e-9);
      const double az = std::atan2(eye.y(), eye.x()) * 180 / M_PI;
      EXPECT_GE(az, 10 - 1e-9);
      EXPECT_LE(az, 80 + 1e-9);
      const Eigen::Vector3d o = c.world_from_cam.inverse() * Eigen::Vector3d::Zero();
      EXPECT_NEAR(o.x() / o.z(), 0, 1e-12);
      EXPECT_NEAR(o.y() / o.z(), 0, 1e-12);
    }
    EXPECT_NE(s.cameras[0].world_from_cam.translation(), s.cameras[1].world_from_cam.translation());
  }
}

TEST(Generator, UnknownIdNamesThePresetPath) {
  const ModelLibrary lib = scenes_test::BoxLibrary(8);
  const ScenePreset p = ParsePreset(BasePreset().dump(), "p.json");  // distractors 9..11
  try {
    GenerateScene(p, lib, 1);
    FAIL() << "unknown id accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()), "p.json: /distractors/0: unknown model id 9");
  }
}

// The shipped preset: objects fit, every object's origin (bottom centre) is in view.
void CheckShippedPreset(const ModelLibrary& lib) {
  const ScenePreset p = FindPreset("tabletop_basic");
  const int scenes = 200;
  int warned = 0;
  for (std::uint64_t seed = 0; seed < scenes; ++seed) {
    std::vector<std::string> warnings;
    const Scene s = GenerateScene(p, lib, SceneSeed(11, seed), &warnings);
    CheckLayout(s, p, lib);
    EXPECT_GE(s.instances.size() + warnings.size(), 4u);
    EXPECT_LE(s.instances.size(), 8u);
    EXPECT_LE(warnings.size(), 1u);  // at most one object left out
    warned += !warnings.empty();
    ASSERT_EQ(s.cameras.size(), static_cast<std::size_t>(p.frames_per_scene));
    for (const CameraSpec& c : s.cameras)
    for (const ObjectInstance& inst : s.instances) {
      const Eigen::Vector3d q = c.world_from_cam.inverse() * inst.world_from_obj.translation();
      ASSERT_GT(q.z(), 0);
      const double u = c.intrinsics.fx * q.x() / q.z() + c.intrinsics.cx;
      const double v = c.intrinsics.fy * q.y() / q.z() + c.intrinsics.cy;
      EXPECT_GT(u, 0);
      EXPECT_LT(u, c.intrinsics.width);
      EXPECT_GT(v, 0);
      EXPECT_LT(v, c.intrinsics.height);
    }
  }
  EXPECT_LE(warned, scenes / 20) << "objects left out in too many scenes";
}

TEST(Generator, ShippedPresetWithBoxModels) { CheckShippedPreset(scenes_test::BoxLibrary()); }

TEST(Generator, ShippedPresetWithBuiltinModels) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  CheckShippedPreset(lib);
}

TEST(Footprint, OverlapTest) {
  ModelInfo info;
  info.min = Eigen::Vector3d(-0.5, -0.5, 0);
  info.size = Eigen::Vector3d(1, 1, 1);
  auto at = [](double x, double y, double yaw_deg) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(x, y, 0);
    return T;
  };
  const Footprint a = FootprintOf(info, at(0, 0, 0));
  EXPECT_TRUE(FootprintsOverlap(a, FootprintOf(info, at(0.9, 0.2, 0))));
  EXPECT_FALSE(FootprintsOverlap(a, FootprintOf(info, at(1.1, 0.2, 0))));
  EXPECT_FALSE(FootprintsOverlap(a, FootprintOf(info, at(1.0, 0.0, 0))));  // touching
  // A diamond (45 deg) reaches 0.7071 from its centre along x.
  EXPECT_TRUE(FootprintsOverlap(a, FootprintOf(info, at(1.15, 0, 45))));
  EXPECT_FALSE(FootprintsOverlap(a, FootprintOf(info, at(1.25, 0, 45))));
  // Corner-to-corner diagonal case only the second box's axes separate.
  EXPECT_FALSE(FootprintsOverlap(a, FootprintOf(info, at(1.2, 1.2, 45))));
  EXPECT_TRUE(FootprintsOverlap(a, FootprintOf(info, at(0.0, 0.0, 30))));  // same centre
  // Growing makes them overlap.
  EXPECT_TRUE(FootprintsOverlap(FootprintOf(info, at(0, 0, 0), 0.06),
                                FootprintOf(info, at(1.1, 0, 0), 0.06)));
}

TEST(ViewSphere, PosesAtRadiusLookingAtCentre) {
  const Eigen::Vector3d center(0.1, -0.2, 0.3);
  for (bool hemisphere : {false, true}) {
    for (int n : {1, 11, 100, 500}) {
      const std::vector<Eigen::Isometry3d> poses = SampleViewSphere(n, 0.8, center, hemisphere);
      ASSERT_EQ(static_cast<int>(poses.size()), n);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      double min_sep = 1e9;
      for (int i = 0; i < n; ++i) {
        const Eigen::Isometry3d& T = poses[i];
        const Eigen::Vector3d eye = T.translation();
        ASSERT_NEAR((eye - center).norm(), 0.8, 1e-12);
        ASSERT_LT((T.linear().col(2) - (center - eye).normalized()).norm(), 1e-12);
        ASSERT_LT((T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity())
                      .cwiseAbs()
                      .maxCoeff(),
                  1e-12);
        if (hemisphere) {
          ASSERT_GE(eye.z(), center.z());
        }
        mean += (eye - center) / 0.8;
        for (int k = 0; k < i; ++k) min_sep = std::min(min_sep, (eye - poses[k].translation()).norm());
      }
      mean /= n;
      if (n >= 100) {
        if (hemisphere) {
          EXPECT_NEAR(mean.z(), 0.5, 0.02);
        } else {
          EXPECT_LT(mean.norm(), 0.02);  // nearly uniform
        }
      }
      if (n > 1) {
        EXPECT_GT(min_sep, 0.8 * 1.0 / std::sqrt(n));  // well spread, no repeats
      }
    }
  }
  // Deterministic.
  const auto a = SampleViewSphere(50, 1.0, center, true);
  const auto b = SampleViewSphere(50, 1.0, center, true);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(a[i].matrix(), b[i].matrix());
  EXPECT_TRUE(SampleViewSphere(0, 1.0, center, true).empty());
}

TEST(SampleLookAt, WithinRangesAndDeterministic) {
  ViewRange view;
  view.distance = {0.5, 2.0};
  view.elevation_deg = {10, 80};
  view.azimuth_deg = {-30, 30};
  const Eigen::Vector3d target(0.2, 0.1, 0.05);
  RandomStream rng(3), rng2(3);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Isometry3d T = SampleLookAt(rng, view, target);
    ASSERT_EQ(T.matrix(), SampleLookAt(rng2, view, target).matrix());
    const Eigen::Vector3d d = T.translation() - target;
    ASSERT_GE(d.norm(), 0.5 - 1e-12);
    ASSERT_LE(d.norm(), 2.0 + 1e-12);
    const double el = std::asin(d.z() / d.norm()) * 180 / M_PI;
    ASSERT_GE(el, 10 - 1e-9);
    ASSERT_LE(el, 80 + 1e-9);
    const double az = std::atan2(d.y(), d.x()) * 180 / M_PI;
    ASSERT_GE(az, -30 - 1e-9);
    ASSERT_LE(az, 30 + 1e-9);
    ASSERT_LT((T.linear().col(2) + d.normalized()).norm(), 1e-12);
    ASSERT_LT(T.linear().col(1).z(), 0);  // image down is world down
  }
}

}  // namespace
}  // namespace testbed

namespace testbed {
namespace {

TEST(ExampleScene, ObjectsRestOnTheTableWithoutOverlap) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const Scene s = LoadScene(
      std::filesystem::path(TESTBED_SOURCE_DIR) / "assets" / "scenes" / "example_scene.json", lib);
  std::vector<Footprint> fps;
  for (const ObjectInstance& inst : s.instances) {
    const ModelInfo& info = lib.Get(inst.obj_id)->info;
    EXPECT_NEAR(inst.world_from_obj.translation().z() + info.min.z(), 0, 1e-9);
    const Footprint f = FootprintOf(info, inst.world_from_obj, 0.005);
    for (const Footprint& g : fps) EXPECT_FALSE(FootprintsOverlap(f, g)) << inst.obj_id;
    fps.push_back(f);
  }
}

}  // namespace
}  // namespace testbed
