// Every scene preset shipped in assets/scenes/ loads and generates valid, deterministic
// scenes with the default model library.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/props.h"
#include "tests/test_paths.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> PresetFiles() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(fs::path(TESTBED_SOURCE_DIR) / "assets" / "scenes")) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    std::stringstream ss;
    ss << in.rdbuf();
    if (ss.str().find("\"generator\"") == std::string::npos) continue;  // a scene file
    files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// A preset that names a model the library cannot load (a manifest missing from the
// checkout, a mesh file left outside it) fails here, not in a user's first generate.
TEST(Presets, EveryModelIdAPresetNamesLoads) {
  const ModelLibrary lib = ModelLibrary::Default();
  for (const fs::path& f : PresetFiles()) {
    SCOPED_TRACE(f.string());
    const ScenePreset p = LoadPreset(f);
    std::vector<int> ids = p.objects;
    ids.insert(ids.end(), p.distractors.begin(), p.distractors.end());
    EXPECT_FALSE(ids.empty());
    for (int id : ids) {
      ASSERT_TRUE(lib.Contains(id)) << f.filename().string() << " names model id " << id
                                    << ", which the default library does not have";
      std::shared_ptr<const Model> m;
      EXPECT_NO_THROW(m = lib.Get(id)) << "model id " << id;
      if (m) EXPECT_FALSE(m->mesh.triangles.empty()) << "model id " << id;
    }
  }
}

TEST(Presets, EveryPresetLoadsAndGenerates) {
  ModelLibrary lib = ModelLibrary::Default();
  const auto files = PresetFiles();
  EXPECT_GE(files.size(), 5u);
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const ScenePreset p = LoadPreset(f);
    AddPropModels(p, &lib);  // presets share prop ids only when their props are equal
    EXPECT_EQ(p.name, f.stem().string());
    if (p.name != "tabletop_basic") {  // the others are paper set-ups and say which
      EXPECT_NE(p.description.find("Paper"), std::string::npos) << "describe the paper set-up";
    }
    if (p.name == "corridor_places" || p.name == "rococo_objects") {
      EXPECT_EQ(p.description.rfind("Paper 001", 0), 0u) << "starts with the paper";
    }
    EXPECT_TRUE(FindPreset(p.name).name == p.name);
    std::vector<std::string> warnings;
    const Scene a = GenerateScene(p, lib, SceneSeed(1, 0), &warnings);
    const Scene b = GenerateScene(p, lib, SceneSeed(1, 0));
    EXPECT_TRUE(a == b);
    std::string error;
    EXPECT_TRUE(a.IsValid(&error)) << error;
    EXPECT_GE(a.instances.size(), static_cast<std::size_t>(std::max(1, p.num_objects.min)));
    EXPECT_FALSE(a.cameras.empty());
    for (const std::string& w : warnings) ADD_FAILURE() << w;
  }
}

TEST(Presets, PaperProtocols) {
  ModelLibrary lib = ModelLibrary::Default();
  for (const char* name : {"shopfloor", "corridor_places"}) AddPropModels(FindPreset(name), &lib);
  const Scene qs = GenerateScene(FindPreset("tabletop_quarter_sphere"), lib, 3);
  EXPECT_EQ(qs.cameras.size(), 11u);
  EXPECT_EQ(qs.instances.size(), 10u);
  const Scene video = GenerateScene(FindPreset("tools_video"), lib, 3);
  EXPECT_EQ(video.cameras.size(), 300u);
  int targets = 0;
  for (const ObjectInstance& i : video.instances) targets += i.is_target;
  EXPECT_EQ(targets, 6);
  const Scene shop = GenerateScene(FindPreset("shopfloor"), lib, 3);
  EXPECT_EQ(shop.cameras.size(), 12u);  // 4 cameras x 3 time steps
  int people = 0;
  for (const ObjectInstance& i : shop.instances) people += !i.track.empty() && !i.is_target;
  EXPECT_EQ(people, 1);
  EXPECT_EQ(shop.support.size_x, 1.6);
  EXPECT_EQ(shop.support.size_y, 0.8);
  // Paper 001: 6 places x 3 visits; 14 objects, 11 trained + 3 controls, Kinect.
  const Scene places = GenerateScene(FindPreset("corridor_places"), lib, 3);
  EXPECT_EQ(places.cameras.size(), 18u);
  for (const CameraSpec& c : places.cameras) EXPECT_EQ(c.sensor, "kinect_v1");
  const ScenePreset rococo = FindPreset("rococo_objects");
  EXPECT_EQ(rococo.objects.size(), 11u);
  EXPECT_EQ(rococo.distractors.size(), 3u);
  const Scene objects = GenerateScene(rococo, lib, 3);
  for (const CameraSpec& c : objects.cameras) {
    EXPECT_EQ(c.sensor, "kinect_v1");
    const double d = c.world_from_cam.translation().norm();
    EXPECT_GT(d, 0.4);
    EXPECT_LT(d, 1.6);
  }
}

// Paper 003's live-test presets (Figs. 4.6-4.8) share tod_validation's camera and table and
// hold what their figures show.
TEST(Presets, TodLiveTestPresets) {
  const ModelLibrary lib = ModelLibrary::Default();
  const ScenePreset val = FindPreset("tod_validation");
  std::map<std::string, ScenePreset> p;
  for (const char* name : {"tod_duplicates", "tod_distractors", "tod_lookalike_absent", "tod_lookalike_both"}) {
    p[name] = FindPreset(name);
    const ScenePreset& q = p[name];
    SCOPED_TRACE(name);
    EXPECT_NE(q.description.find("Fig. 4."), std::string::npos);
    EXPECT_EQ(q.camera.sensor, "kinect_v1");
    EXPECT_EQ(q.camera.intrinsics.fx, val.camera.intrinsics.fx);
    EXPECT_EQ(q.camera.intrinsics.width, val.camera.intrinsics.width);
    EXPECT_EQ(q.camera.view.distance.min, val.camera.view.distance.min);
    EXPECT_EQ(q.camera.view.distance.max, val.camera.view.distance.max);
    EXPECT_EQ(q.support.size_x, val.support.size_x);
    EXPECT_EQ(q.objects, (std::vector<int>{1, 2, 3, 4}));  // the modelbase
  }
  ASSERT_TRUE(lib.Contains(101)) << "the real models ship in assets/models/real";
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    auto content = [&](const char* name, std::map<int, int>* targets, std::set<int>* distractors) {
      std::vector<std::string> warnings;
      const Scene s = GenerateScene(p[name], lib, SceneSeed(2, seed), &warnings);
      for (const std::string& w : warnings) ADD_FAILURE() << name << ": " << w;
      for (const ObjectInstance& i : s.instances) {
        if (i.is_target) ++(*targets)[i.obj_id];
        else distractors->insert(i.obj_id);
      }
    };
    std::map<int, int> t;
    std::set<int> d;
    content("tod_duplicates", &t, &d);  // 3 boxes + 2-4 copies (Fig. 4.6)
    int instances = 0;
    for (const auto& [id, n] : t) instances += n;
    EXPECT_EQ(t.size(), 3u);
    EXPECT_GE(instances, 5);
    EXPECT_LE(instances, 7);
    EXPECT_TRUE(d.empty());
    t.clear();
    content("tod_distractors", &t, &d);  // 3 boxes among 6-8 untrained textured objects
    EXPECT_EQ(t.size(), 3u);
    EXPECT_GE(d.size(), 6u);
    EXPECT_LE(d.size(), 8u);
    for (int id : d) EXPECT_TRUE(id == 5 || id == 6 || (id >= 101 && id <= 110)) << id;
    t.clear();
    d.clear();
    content("tod_lookalike_absent", &t, &d);  // the look-alike without its original
    EXPECT_EQ(d, (std::set<int>{17}));
    EXPECT_EQ(t.count(3), 0u);
    EXPECT_EQ(t.size(), 2u);
    t.clear();
    d.clear();
    content("tod_lookalike_both", &t, &d);  // and with it
    EXPECT_EQ(d, (std::set<int>{17}));
    EXPECT_EQ(t.count(3), 1u);
    EXPECT_EQ(t.size(), 3u);
    d.clear();
  }
}

}  // namespace
}  // namespace testbed
