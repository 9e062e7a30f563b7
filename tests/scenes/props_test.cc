// Props (scenes/props.h): the visible bin walls, paper 004's walking person, paper 001's
// corridor places; moving scenes (tracks, SceneAtFrame) and their scene-file round trip.
#include "scenes/props.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "scenes/scene_io.h"

namespace testbed {
namespace {

using nlohmann::json;

json BinPreset() {
  return json::parse(R"({
    "name": "bin_test", "generator": "tabletop",
    "objects": [1, 2, 5, 12], "num_objects": 4,
    "support": {"size_x": 1.0, "size_y": 0.7},
    "placement": "drop",
    "bin": {"size_x": 0.36, "size_y": 0.26, "height": 0.12, "wall_thickness": 0.012},
    "camera": {"intrinsics": {"width": 64, "height": 48, "fx": 60, "fy": 60, "cx": 31.5, "cy": 23.5},
               "distance": 0.8, "elevation_deg": 60}
  })");
}

ScenePreset Parse(const json& j) { return ParsePreset(j.dump(), "p.json"); }

std::string PresetError(const json& j) {
  try {
    Parse(j);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

TEST(Props, BinWallsAreAVisibleNonTargetInstanceWhereThePhysicsWallsAre) {
  const ScenePreset p = Parse(BinPreset());
  ModelLibrary lib = ModelLibrary::Builtin();
  // Without the props the generator refuses (names the id and the fix).
  try {
    GenerateScene(p, lib, 1);
    ADD_FAILURE() << "expected a SceneError";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("prop model 900"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("AddPropModels"), std::string::npos) << e.what();
  }
  AddPropModels(p, &lib);
  ASSERT_TRUE(lib.Contains(kBinPropId));
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Scene s = GenerateScene(p, lib, SceneSeed(5, seed));
    ASSERT_EQ(s.instances.size(), 5u);
    const ObjectInstance& bin = s.instances.back();
    EXPECT_EQ(bin.obj_id, kBinPropId);
    EXPECT_FALSE(bin.is_target);
    EXPECT_TRUE(bin.world_from_obj.matrix().isIdentity());
    for (std::size_t i = 0; i + 1 < s.instances.size(); ++i) {
      EXPECT_TRUE(s.instances[i].is_target);
      EXPECT_FALSE(IsPropId(s.instances[i].obj_id));
      // Settled inside the rendered walls (bounding-box centre).
      const ModelInfo& info = lib.Get(s.instances[i].obj_id)->info;
      const Eigen::Vector3d c = s.instances[i].world_from_obj * (info.min + 0.5 * info.size);
      EXPECT_LT(std::abs(c.x()), 0.18 + 1e-6);
      EXPECT_LT(std::abs(c.y()), 0.13 + 1e-6);
    }
  }
  // The rendered walls: inner faces exactly at the physics walls' inner faces, the given
  // thickness and height, and no vertex inside the drop area.
  const Mesh& m = lib.Get(kBinPropId)->mesh;
  const Eigen::AlignedBox3f box = m.BoundingBox();
  EXPECT_NEAR(box.min().x(), -0.18 - 0.012, 1e-6);
  EXPECT_NEAR(box.max().y(), 0.13 + 0.012, 1e-6);
  EXPECT_NEAR(box.min().z(), 0.0, 1e-6);
  EXPECT_NEAR(box.max().z(), 0.12, 1e-6);
  for (const Eigen::Vector3f& v : m.positions) {
    EXPECT_TRUE(std::abs(v.x()) >= 0.18f - 1e-6f || std::abs(v.y()) >= 0.13f - 1e-6f) << v.transpose();
  }
  // Invisible bin: physics only, no prop.
  json j = BinPreset();
  j["bin"]["visible"] = false;
  const ScenePreset q = Parse(j);
  EXPECT_TRUE(PropIds(q).empty());
  EXPECT_EQ(GenerateScene(q, lib, 1).instances.size(), 4u);
}

TEST(Props, PresetKeysAreStrict) {
  json j = BinPreset();
  j["bin"]["colour"] = {1, 0, 0};
  EXPECT_NE(PresetError(j).find("/bin"), std::string::npos);
  j = BinPreset();
  j["person"] = {{"height", 1.7}};
  EXPECT_NE(PresetError(j).find("/person: needs the shopfloor rig"), std::string::npos) << PresetError(j);
  j = BinPreset();
  j["places"] = json::object();
  EXPECT_NE(PresetError(j).find("/places: only with"), std::string::npos) << PresetError(j);
  j = BinPreset();
  j["floor"] = {{"z", 0.2}};
  EXPECT_NE(PresetError(j).find("/floor/z: must be < 0"), std::string::npos) << PresetError(j);
}

TEST(Props, PersonWalksPastTheTableAcrossTheShopfloorTimeSteps) {
  const ScenePreset p = FindPreset("shopfloor");
  ASSERT_TRUE(p.person.enabled);
  const int steps = p.rig.shopfloor_frames;
  ASSERT_GE(steps, 2);
  ModelLibrary lib = ModelLibrary::Builtin();
  AddPropModels(p, &lib);
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    SCOPED_TRACE(seed);
    const Scene s = GenerateScene(p, lib, SceneSeed(11, seed));
    EXPECT_TRUE(s == GenerateScene(p, lib, SceneSeed(11, seed)));
    ASSERT_EQ(s.cameras.size(), static_cast<std::size_t>(4 * steps));
    for (std::size_t k = 0; k < s.cameras.size(); ++k) {
      EXPECT_EQ(s.cameras[k].frame, static_cast<int>(k / 4));
      // The same four fixed cameras at every step.
      EXPECT_TRUE(s.cameras[k].world_from_cam.isApprox(s.cameras[k % 4].world_from_cam, 0));
    }
    int people = 0;
    for (const ObjectInstance& inst : s.instances) {
      if (inst.track.empty()) {
        EXPECT_FALSE(inst.obj_id >= kFirstPersonPropId && inst.obj_id < kFirstPersonPropId + kPersonPhases);
        continue;
      }
      ++people;
      EXPECT_FALSE(inst.is_target);
      ASSERT_EQ(inst.track.size(), static_cast<std::size_t>(steps));
      EXPECT_EQ(inst.obj_id, inst.track[0].obj_id);
      std::set<int> phases;
      for (int f = 0; f < steps; ++f) {
        const InstanceKey& key = inst.track[f];
        phases.insert(key.obj_id);
        EXPECT_GE(key.obj_id, kFirstPersonPropId);
        EXPECT_LT(key.obj_id, kFirstPersonPropId + kPersonPhases);
        const Eigen::Vector3d at = key.world_from_obj.translation();
        EXPECT_DOUBLE_EQ(at.z(), p.floor.z);  // feet on the floor
        EXPECT_LE(std::abs(at.x()), 0.5 * p.rig.shopfloor.size_x);
        EXPECT_LE(std::abs(at.y()), 0.5 * p.rig.shopfloor.size_y);
        // Clear of the table (its half width plus the clearance).
        EXPECT_GE(std::abs(at.y()), 0.5 * p.support.size_y + p.person.clearance);
        if (f > 0) {
          const Eigen::Vector3d step = at - inst.track[f - 1].world_from_obj.translation();
          EXPECT_NEAR(step.norm(), p.person.speed * p.person.frame_interval_s, 1e-9);
          EXPECT_NEAR(step.y(), 0, 1e-12);
          // Facing the way it walks (model x forward).
          EXPECT_GT(step.dot(key.world_from_obj.linear().col(0)), 0);
        }
        // What the cameras of step f see: the person at key f, everything else static.
        const Scene seen = SceneAtFrame(s, f);
        EXPECT_FALSE(HasMotion(seen));
        ASSERT_EQ(seen.instances.size(), s.instances.size());
      }
      EXPECT_GE(phases.size(), 2u) << "the gait phase changes while walking";
    }
    EXPECT_EQ(people, 1);
    EXPECT_TRUE(HasMotion(s));
  }
  // The person's mesh: standing on z = 0, about `height` tall; phases differ.
  const Mesh& a = lib.Get(kFirstPersonPropId)->mesh;
  const Mesh& b = lib.Get(kFirstPersonPropId + kPersonPhases / 4)->mesh;
  EXPECT_NEAR(a.BoundingBox().max().z(), p.person.height, 0.05);
  EXPECT_NEAR(a.BoundingBox().min().z(), 0.0, 0.05);
  EXPECT_GT((a.BoundingBox().max() - b.BoundingBox().max()).norm() +
                (a.BoundingBox().min() - b.BoundingBox().min()).norm(),
            0.05);
}

TEST(Props, MovingSceneRoundTripsThroughSceneFiles) {
  const ScenePreset p = FindPreset("shopfloor");
  ModelLibrary lib = ModelLibrary::Builtin();
  AddPropModels(p, &lib);
  const Scene s = GenerateScene(p, lib, 42);
  const Scene back = ParseScene(SceneToJson(s), "s.json");
  EXPECT_TRUE(back == s);
  // A track whose first key disagrees with the instance is rejected.
  json j = json::parse(SceneToJson(s));
  for (auto& inst : j["instances"]) {
    if (inst.contains("track")) inst["track"][0]["obj_id"] = inst["obj_id"].get<int>() == 910 ? 911 : 910;
  }
  EXPECT_THROW(ParseScene(j.dump(), "s.json"), SceneError);
}

// Unit vector of the camera's optical axis (world).
Eigen::Vector3d Axis(const CameraSpec& c) { return c.world_from_cam.linear().col(2); }

TEST(Props, CorridorPlacesAreRevisitedFromTheTableIAngles) {
  const ScenePreset p = FindPreset("corridor_places");
  const PlacesOptions& o = p.places;
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(p, &lib);
  const CorridorGeometry g = CorridorLayout(o);
  ASSERT_EQ(static_cast<int>(g.places.size()), o.places);
  std::vector<double> angles;
  for (std::uint64_t seed = 0; seed < 4; ++seed) {
    SCOPED_TRACE(seed);
    const Scene s = GenerateScene(p, lib, SceneSeed(3, seed));
    EXPECT_TRUE(s == GenerateScene(p, lib, SceneSeed(3, seed)));
    ASSERT_EQ(s.cameras.size(), static_cast<std::size_t>(o.places * o.views_per_place));
    // One poster instance per place, non-target, ids 920 + k; the shell too.
    std::set<int> posters;
    for (const ObjectInstance& inst : s.instances) {
      if (IsPropId(inst.obj_id)) {
        EXPECT_FALSE(inst.is_target);
        if (inst.obj_id >= kFirstPosterPropId) posters.insert(inst.obj_id - kFirstPosterPropId);
      } else {
        EXPECT_TRUE(inst.is_target);
        // Standing on a cabinet top.
        const double z = inst.world_from_obj.translation().z() + lib.Get(inst.obj_id)->info.min.z();
        bool on_top = false;
        for (const Eigen::Vector3d& top : g.cabinet_tops) on_top |= std::abs(z - top.z()) < 1e-9;
        EXPECT_TRUE(on_top);
      }
    }
    EXPECT_EQ(static_cast<int>(posters.size()), o.places);
    for (std::size_t k = 0; k < s.cameras.size(); ++k) {
      const PlaceGeometry& pl = g.places[k % o.places];  // pass-major: revisits
      const CameraSpec& cam = s.cameras[k];
      const Eigen::Vector3d eye = cam.world_from_cam.translation();
      // Inside the corridor.
      EXPECT_LT(std::abs(eye.x()), 0.5 * o.length);
      EXPECT_LT(std::abs(eye.y()), 0.5 * o.width);
      EXPECT_GT(eye.z(), 0);
      EXPECT_LT(eye.z(), o.height);
      // Looking at the wall with the poster, horizontally, at the drawn angle.
      const Eigen::Vector3d axis = Axis(cam);
      EXPECT_NEAR(axis.z(), 0, 1e-9);
      const double cos_a = -axis.dot(pl.normal);
      EXPECT_GE(cos_a, std::cos(o.angle_deg.max * M_PI / 180) - 1e-9);
      angles.push_back(std::atan2(-axis.dot(pl.along), cos_a) * 180 / M_PI);
      // The poster centre is in front, within the offset of the optical axis.
      const Eigen::Vector3d q = cam.world_from_cam.inverse() * pl.poster_centre;
      EXPECT_GT(q.z(), 0.3);
      EXPECT_LE(std::hypot(q.x(), q.y()), std::sqrt(2.0) * o.offset + 1e-6);
      // Some of the poster is in the image.
      const CameraIntrinsics& K = cam.intrinsics;
      EXPECT_LT(std::abs(q.x()) - 0.5 * o.poster_width, q.z() * 0.5 * K.width / K.fx);
      EXPECT_LT(std::abs(q.y()) - 0.5 * o.poster_height, q.z() * 0.5 * K.height / K.fy);
    }
  }
  // The angles cover the paper's -60..60 deg.
  EXPECT_LT(*std::min_element(angles.begin(), angles.end()), -40);
  EXPECT_GT(*std::max_element(angles.begin(), angles.end()), 40);
  // Posters differ from each other (each place is recognisable).
  const auto t0 = lib.Get(kFirstPosterPropId)->mesh.materials[0].texture;
  const auto t1 = lib.Get(kFirstPosterPropId + 1)->mesh.materials[0].texture;
  ASSERT_TRUE(t0 && t1);
  EXPECT_NE(t0->rgb, t1->rgb);
}

TEST(Props, PlacesPresetIsStrict) {
  json j = json::parse(R"({
    "name": "p", "generator": "places", "objects": [1], "num_objects": 1,
    "support": {"size_x": 10, "size_y": 2},
    "places": {"length": 10, "width": 2, "cabinets": 2},
    "camera": {"intrinsics": {"width": 64, "height": 48, "fx": 60, "fy": 60, "cx": 31.5, "cy": 23.5},
               "distance": 1, "elevation_deg": 10}
  })");
  EXPECT_EQ(PresetError(j), "");
  json k = j;
  k["places"]["posters"] = 3;
  EXPECT_NE(PresetError(k).find("/places"), std::string::npos);
  k = j;
  k["support"]["size_x"] = 9;
  EXPECT_NE(PresetError(k).find("corridor floor"), std::string::npos) << PresetError(k);
  k = j;
  k["places"]["angle_deg"] = {{"min", -90}, {"max", 0}};
  EXPECT_NE(PresetError(k).find("/places/angle_deg/min"), std::string::npos) << PresetError(k);
  k = j;
  k["rig"] = {{"type", "turntable"}};
  EXPECT_NE(PresetError(k).find("not used by generator"), std::string::npos) << PresetError(k);
  k = j;
  k["num_objects"] = 3;
  k["objects"] = {1, 2, 3};
  EXPECT_NE(PresetError(k).find("cabinets"), std::string::npos) << PresetError(k);
  k = j;
  k.erase("places");
  EXPECT_NE(PresetError(k).find("needs \"places\""), std::string::npos) << PresetError(k);
  k = j;
  k["places"]["offset_height"] = 2;
  EXPECT_NE(PresetError(k).find("/places/offset_height"), std::string::npos) << PresetError(k);
}

// Fig. 8's grid: a fixed displacement along the wall and in height puts every view's
// optical axis at that offset from the poster centre (frontal views).
TEST(Props, PlacesFixedDisplacementIsTheGridPosition) {
  ScenePreset p = FindPreset("p001_pattern");
  p.places.angle_deg = {0, 0};
  p.places.offset_along = Range{0.33, 0.33};
  p.places.offset_height = Range{-0.33, -0.33};
  ModelLibrary lib = ModelLibrary::Default();
  AddPropModels(p, &lib);
  const PlaceGeometry pl = CorridorLayout(p.places).places.at(0);
  const Scene s = GenerateScene(p, lib, SceneSeed(5, 0));
  ASSERT_FALSE(s.cameras.empty());
  for (const CameraSpec& cam : s.cameras) {
    const Eigen::Vector3d d = cam.world_from_cam.translation() - pl.poster_centre;
    EXPECT_NEAR(d.dot(pl.along), 0.33, 1e-9);
    EXPECT_NEAR(d.z(), -0.33, 1e-9);
    EXPECT_NEAR(d.dot(pl.normal), p.places.distance.min, 1e-9);
  }
}

}  // namespace
}  // namespace testbed
