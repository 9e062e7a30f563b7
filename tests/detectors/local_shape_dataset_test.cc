// Paper 002's dataset protocol: the object set in its four geometric groups
// (models/shape_catalogue.h) and the preset p002_dataset that draws scenes of 10 objects
// from it (assets/scenes/p002_dataset.json).
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/random.h"
#include "models/shape_catalogue.h"
#include "scenes/generators.h"
#include "scenes/preset.h"

namespace testbed {
namespace {

TEST(LocalShapeDataset, FortyFiveOrMoreModelsInTheFourGroups) {
  const ModelLibrary lib = ModelLibrary::Default();
  std::map<ShapeGroup, int> per_group;
  std::set<int> ids;
  for (const std::string& name : PaperObjectSet()) {
    SCOPED_TRACE(name);
    const std::optional<ShapeGroup> g = PaperShapeGroup(name);
    ASSERT_TRUE(g.has_value());
    ++per_group[*g];
    ids.insert(lib.IdOf(name));
  }
  EXPECT_GE(ids.size(), 45u);  // the paper's 45 models
  for (ShapeGroup g : {ShapeGroup::kComplex, ShapeGroup::kConvex, ShapeGroup::kCylindrical, ShapeGroup::kFlat})
    EXPECT_GE(per_group[g], 8) << ShapeGroupName(g);
  // The catalogue's own models carry their group as their category.
  for (int id = kShapeCatalogueFirstId; id <= kShapeCatalogueLastId; ++id) {
    const std::shared_ptr<const Model> m = lib.Get(id);
    EXPECT_EQ(m->category, ShapeGroupName(*PaperShapeGroup(m->name))) << m->name;
    EXPECT_GT(m->info.diameter, 0.04) << m->name;
    EXPECT_LT(m->info.diameter, 0.4) << m->name;
  }
  EXPECT_FALSE(PaperShapeGroup("tea_box_peach").has_value());
}

TEST(LocalShapeDataset, PresetDrawsTenObjectsOfTheSetAndElevenQuarterSphereViews) {
  const ModelLibrary lib = ModelLibrary::Default();
  const ScenePreset preset = FindPreset("p002_dataset");
  std::set<int> set_ids;
  for (const std::string& name : PaperObjectSet()) set_ids.insert(lib.IdOf(name));
  EXPECT_EQ(std::set<int>(preset.objects.begin(), preset.objects.end()), set_ids);
  const Scene s = GenerateScene(preset, lib, SceneSeed(1001, 0));
  ASSERT_EQ(s.instances.size(), 10u);
  EXPECT_EQ(s.cameras.size(), 11u);
  for (const ObjectInstance& in : s.instances) {
    EXPECT_TRUE(set_ids.count(in.obj_id)) << in.obj_id;
    // Settled by physics onto the table (z = 0), inside the 50 x 40 cm area (+ lean).
    EXPECT_GT(in.world_from_obj.translation().z(), -0.01) << in.obj_id;
    EXPECT_LT(in.world_from_obj.translation().z(), 0.3) << in.obj_id;
    EXPECT_LT(std::abs(in.world_from_obj.translation().x()), 0.4) << in.obj_id;
  }
  for (const CameraSpec& c : s.cameras) {
    const Eigen::Vector3d eye = c.world_from_cam.translation();
    EXPECT_NEAR(eye.norm(), 0.8, 0.1);  // 0.8 m from the scene centre
    EXPECT_GE(eye.z(), -1e-6);
  }
}

}  // namespace
}  // namespace testbed
