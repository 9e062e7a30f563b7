// Every scene preset shipped in assets/scenes/ loads and generates valid, deterministic
// scenes with the default model library.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/props.h"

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

}  // namespace
}  // namespace testbed
