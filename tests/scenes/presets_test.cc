// Every scene preset shipped in assets/scenes/ loads and generates valid, deterministic
// scenes with the default model library.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "models/model_library.h"
#include "scenes/generators.h"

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
  const ModelLibrary lib = ModelLibrary::Default();
  const auto files = PresetFiles();
  EXPECT_GE(files.size(), 5u);
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    const ScenePreset p = LoadPreset(f);
    EXPECT_EQ(p.name, f.stem().string());
    if (p.name != "tabletop_basic")  // the others are paper set-ups and say which
      EXPECT_NE(p.description.find("Paper"), std::string::npos) << "describe the paper set-up";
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
  const ModelLibrary lib = ModelLibrary::Default();
  const Scene qs = GenerateScene(FindPreset("tabletop_quarter_sphere"), lib, 3);
  EXPECT_EQ(qs.cameras.size(), 11u);
  EXPECT_EQ(qs.instances.size(), 10u);
  const Scene video = GenerateScene(FindPreset("tools_video"), lib, 3);
  EXPECT_EQ(video.cameras.size(), 300u);
  int targets = 0;
  for (const ObjectInstance& i : video.instances) targets += i.is_target;
  EXPECT_EQ(targets, 6);
  const Scene shop = GenerateScene(FindPreset("shopfloor"), lib, 3);
  EXPECT_EQ(shop.cameras.size(), 4u);
  EXPECT_EQ(shop.support.size_x, 1.6);
  EXPECT_EQ(shop.support.size_y, 0.8);
}

}  // namespace
}  // namespace testbed
