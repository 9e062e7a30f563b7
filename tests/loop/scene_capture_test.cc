// The one generate-a-scene-then-render step (tools/loop/scene_capture.h): `generate`
// (GenerateDataset) and the closed loop (RunClosedLoop) write the same scene folders for the
// same preset and seed; the step is deterministic across thread counts; a sweep's scene
// statistics carry the "scene" knob; scene_stats.json is the sim writer's text.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "tests/test_util.h"
#include "tools/loop/closed_loop.h"
#include "tools/loop/generate.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

// Relative path -> bytes of every file under dir/split.
std::map<std::string, std::string> SplitFiles(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir / "test")) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).generic_string()] = test::ReadFile(e.path());
  }
  return files;
}

GenerateOptions Generate(const fs::path& out, int threads) {
  GenerateOptions o;
  o.preset = FindPreset("tiny_test");
  o.scenes = 3;
  o.seed = 7;
  o.out = out;
  o.threads = threads;
  o.progress = false;
  return o;
}

TEST(SceneCapture, GenerateAndTheClosedLoopWriteTheSameScenes) {
  const fs::path root = test::TempDir("same");
  const GenerateResult g = GenerateDataset(Generate(root / "gen", 1));
  EXPECT_EQ(g.scenes_written, 3);
  EXPECT_EQ(g.frames, 3);
  ClosedLoopOptions o;
  o.preset = FindPreset("tiny_test");
  o.detector = "gt-perturbed";
  o.scenes = 3;
  o.seed = 7;
  o.threads = 2;
  o.compute_vsd = false;
  const ClosedLoopResult r = RunClosedLoop(o, root / "bench");
  EXPECT_EQ(r.measures.images, 3);
  const auto gen = SplitFiles(root / "gen");
  const auto loop = SplitFiles(root / "bench" / "dataset");
  ASSERT_FALSE(gen.empty());
  EXPECT_EQ(gen.size(), loop.size());
  for (const auto& [name, bytes] : gen) {
    ASSERT_TRUE(loop.count(name)) << name;
    EXPECT_TRUE(loop.at(name) == bytes) << name << " differs between generate and the closed loop";
  }
  EXPECT_EQ(test::ReadFile(root / "gen" / "test_targets_bop19.json"),
            test::ReadFile(root / "bench" / "dataset" / "test_targets_bop19.json"));
  EXPECT_EQ(test::ReadFile(root / "gen" / "camera.json"), test::ReadFile(root / "bench" / "dataset" / "camera.json"));
}

TEST(SceneCapture, GenerateIsTheSameForAnyThreadCount) {
  const fs::path root = test::TempDir("threads");
  GenerateDataset(Generate(root / "t1", 1));
  GenerateDataset(Generate(root / "t2", 2));
  EXPECT_EQ(SplitFiles(root / "t1"), SplitFiles(root / "t2"));
  EXPECT_EQ(test::ReadFile(root / "t1" / "stats.json"), test::ReadFile(root / "t2" / "stats.json"));
  // A rerun keeps every finished scene.
  const GenerateResult again = GenerateDataset(Generate(root / "t1", 1));
  EXPECT_EQ(again.scenes_written, 0);
  EXPECT_EQ(again.scenes_skipped, 3);
}

TEST(SceneCapture, ASweepsScenesCarryTheSceneKnob) {
  const fs::path root = test::TempDir("knob");
  ClosedLoopOptions o;
  o.preset = FindPreset("tiny_test");
  o.detector = "gt-perturbed";
  o.scenes = 2;
  o.seed = 7;
  o.compute_vsd = false;
  o.kind = "sweep";
  RunClosedLoop(o, root / "sweep");
  const std::string stats = test::ReadFile(root / "sweep" / "dataset" / "test" / "000001" / "scene_stats.json");
  EXPECT_NE(stats.find("\"scene\": \"000001\""), std::string::npos) << stats;
  o.kind = "bench";
  RunClosedLoop(o, root / "bench");
  const std::string plain = test::ReadFile(root / "bench" / "dataset" / "test" / "000001" / "scene_stats.json");
  EXPECT_EQ(plain.find("\"scene\":"), std::string::npos) << plain;
}

}  // namespace
}  // namespace testbed
