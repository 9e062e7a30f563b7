// The tabletop generator's object-choice keys: "duplicates" (extra copies of chosen
// targets), "always_objects" (targets of every scene) and "absent_objects" (listed, never
// placed): parsing, errors, and what the generated scenes hold.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "scenes/generators.h"
#include "preset_errors.h"
#include "test_library.h"

namespace testbed {
namespace {

using nlohmann::json;
using scenes_test::ExpectPresetError;
using scenes_test::PresetError;

json Base() {
  return json::parse(R"({
    "name": "objects_test",
    "generator": "tabletop",
    "objects": [1, 2, 3, 4, 5, 6],
    "num_objects": {"min": 2, "max": 4},
    "distractors": [9, 10, 11],
    "num_distractors": {"min": 0, "max": 2},
    "support": {"size_x": 1.2, "size_y": 1.0},
    "placement_area": {"size_x": 1.2, "size_y": 1.0},
    "min_gap": 0.01,
    "camera": {
      "intrinsics": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5},
      "distance": 1.0,
      "elevation_deg": 60
    }
  })");
}

// Target ids of a scene with their instance counts; distractor ids.
struct Content {
  std::map<int, int> targets;
  std::set<int> distractors;
  int target_instances = 0;
};
Content ContentOf(const Scene& s) {
  Content c;
  for (const ObjectInstance& i : s.instances) {
    if (i.is_target) {
      ++c.targets[i.obj_id];
      ++c.target_instances;
    } else {
      c.distractors.insert(i.obj_id);
    }
  }
  return c;
}

TEST(PresetObjects, ParsesKeysWithDefaults) {
  const ScenePreset d = ParsePreset(Base().dump(), "p.json");
  EXPECT_EQ(d.duplicates.min, 0);
  EXPECT_EQ(d.duplicates.max, 0);
  EXPECT_TRUE(d.always_objects.empty());
  EXPECT_TRUE(d.absent_objects.empty());
  json j = Base();
  j["duplicates"] = {{"min", 1}, {"max", 3}};
  j["always_objects"] = {2, 5};
  j["absent_objects"] = {6};
  const ScenePreset p = ParsePreset(j.dump(), "p.json");
  EXPECT_EQ(p.duplicates.min, 1);
  EXPECT_EQ(p.duplicates.max, 3);
  EXPECT_EQ(p.always_objects, (std::vector<int>{2, 5}));
  EXPECT_EQ(p.absent_objects, (std::vector<int>{6}));
  j["duplicates"] = 2;  // a fixed number
  EXPECT_EQ(ParsePreset(j.dump(), "p.json").duplicates.max, 2);
}

TEST(PresetObjects, BadValuesNameThePath) {
  const json base = Base();
  json j = base;
  j["duplicates"] = {{"min", -1}, {"max", 2}};
  ExpectPresetError(j, "/duplicates/min", "must be >= 0");
  j = base;
  j["duplicates"] = {{"min", 3}, {"max", 2}};
  ExpectPresetError(j, "/duplicates/max", "must be >= min");
  j = base;
  j["duplicates"] = 65;
  ExpectPresetError(j, "/duplicates", "must be <= 64");
  j = base;
  j["always_objects"] = {2, 9};
  ExpectPresetError(j, "/always_objects/1", "not listed in /objects");
  j = base;
  j["always_objects"] = {2, 2};
  ExpectPresetError(j, "/always_objects/1", "duplicate");
  j = base;
  j["always_objects"] = {1, 2, 3};
  ExpectPresetError(j, "/num_objects/min", "must be >= 3 (the number of /always_objects)");
  j = base;
  j["absent_objects"] = {7};
  ExpectPresetError(j, "/absent_objects/0", "not listed in /objects");
  j = base;
  j["always_objects"] = {1};
  j["absent_objects"] = {4, 1};
  ExpectPresetError(j, "/absent_objects/1", "also listed in /always_objects");
  j = base;
  j["absent_objects"] = {1, 2, 3};
  ExpectPresetError(j, "/num_objects/max", "must be <= 3 (the number of listed objects not in /absent_objects)");
}

TEST(PresetObjects, AbsentKeysGiveTheSameScenesAsDefaults) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  const ScenePreset a = ParsePreset(Base().dump(), "p.json");
  json j = Base();
  j["duplicates"] = 0;
  j["always_objects"] = json::array();
  j["absent_objects"] = json::array();
  const ScenePreset b = ParsePreset(j.dump(), "p.json");
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    EXPECT_TRUE(GenerateScene(a, lib, SceneSeed(3, seed)) == GenerateScene(b, lib, SceneSeed(3, seed)));
  }
}

TEST(PresetObjects, DuplicatesCopyChosenTargetsAndDoNotOverlap) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  const ScenePreset plain = ParsePreset(Base().dump(), "p.json");
  json j = Base();
  j["duplicates"] = {{"min", 1}, {"max", 3}};
  const ScenePreset dup = ParsePreset(j.dump(), "p.json");
  std::set<int> counts;
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    SCOPED_TRACE(seed);
    std::vector<std::string> warnings;
    const Scene s = GenerateScene(dup, lib, SceneSeed(9, seed), &warnings);
    ASSERT_TRUE(warnings.empty()) << warnings.front();
    EXPECT_TRUE(s == GenerateScene(dup, lib, SceneSeed(9, seed)));  // deterministic
    const Content c = ContentOf(s);
    const Content p = ContentOf(GenerateScene(plain, lib, SceneSeed(9, seed)));
    // Same choice of objects and distractors as without duplicates (own random stream),
    // plus 1-3 extra instances of those targets.
    std::set<int> ids, plain_ids;
    for (const auto& [id, n] : c.targets) ids.insert(id);
    for (const auto& [id, n] : p.targets) plain_ids.insert(id);
    EXPECT_EQ(ids, plain_ids);
    EXPECT_EQ(c.distractors, p.distractors);
    const int extra = c.target_instances - static_cast<int>(c.targets.size());
    EXPECT_GE(extra, 1);
    EXPECT_LE(extra, 3);
    counts.insert(extra);
    // Upright on the table, footprints (grown by a bit less than min_gap / 2) disjoint.
    std::vector<Footprint> fps;
    for (const ObjectInstance& inst : s.instances) {
      const ModelInfo& info = lib.Get(inst.obj_id)->info;
      ASSERT_NEAR(inst.world_from_obj.translation().z() + info.min.z(), 0.0, 1e-12);
      const Footprint f = FootprintOf(info, inst.world_from_obj, 0.5 * dup.min_gap - 1e-9);
      for (const Footprint& other : fps) ASSERT_FALSE(FootprintsOverlap(f, other));
      fps.push_back(f);
    }
  }
  EXPECT_EQ(counts, (std::set<int>{1, 2, 3}));
  // No target drawn: no duplicates either.
  j["num_objects"] = 0;
  const Content none = ContentOf(GenerateScene(ParsePreset(j.dump(), "p.json"), lib, 5));
  EXPECT_EQ(none.target_instances, 0);
}

TEST(PresetObjects, AlwaysObjectsInEverySceneAbsentOnesInNone) {
  const ModelLibrary lib = scenes_test::BoxLibrary();
  json j = Base();
  j["always_objects"] = {3};
  j["absent_objects"] = {1, 6};
  const ScenePreset p = ParsePreset(j.dump(), "p.json");
  std::map<int, int> seen;
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    const Content c = ContentOf(GenerateScene(p, lib, SceneSeed(4, seed)));
    EXPECT_EQ(c.targets.count(3), 1u) << seed;
    EXPECT_EQ(c.targets.count(1) + c.targets.count(6), 0u) << seed;
    EXPECT_GE(c.target_instances, 2);
    EXPECT_LE(c.target_instances, 4);
    for (const auto& [id, n] : c.targets) seen[id] += n;
  }
  // The others (2, 4, 5) are drawn: each appears in some scenes, not in all.
  for (int id : {2, 4, 5}) {
    EXPECT_GT(seen[id], 0) << id;
    EXPECT_LT(seen[id], 100) << id;
  }
}

TEST(PresetObjects, PlacesGeneratorRejectsTheKeys) {
  for (const char* key : {"duplicates", "always_objects", "absent_objects"}) {
    json j = json::parse(R"({"name": "x", "generator": "places", "objects": [1, 2],
      "num_objects": 1,
      "support": {"size_x": 14, "size_y": 2.2},
      "places": {"length": 14, "width": 2.2},
      "camera": {"intrinsics": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5},
                 "distance": 1.0, "elevation_deg": 10}})");
    j[key] = std::string(key) == "duplicates" ? json(1) : json::array({1});
    ExpectPresetError(j, std::string("/") + key, "not used by generator \"places\"");
  }
}

}  // namespace
}  // namespace testbed
