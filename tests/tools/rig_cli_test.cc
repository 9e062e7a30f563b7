// End-to-end test of multi-sensor rigs: `testbed generate` on a preset with
// camera.rig_sensors writes one BOP split per sensor (test_{name}, camera_{name}.json),
// with the same image ids, GT poses related by the rig extrinsics, and masks for every
// sensor; resume and merge work on the multi-split dataset.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>

#include "scenes/generators.h"
#include "sim/bop_dataset.h"
#include "tests/cli_test_util.h"
#include "tests/test_paths.h"
#include "tests/test_util.h"

namespace fs = std::filesystem;
using testbed::test::ReadFile;
using testbed::test::TempDir;

namespace {

using cli_test::Result;
using cli_test::RunTestbed;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    if (rel.rfind("generate_", 0) == 0) continue;  // wall-clock timing differs
    files[rel] = ReadFile(e.path());
  }
  return files;
}

const std::string kPreset = std::string(TESTBED_SOURCE_DIR) + "/assets/scenes/kinect_rig_example.json";

}  // namespace

TEST(RigPreset, ParsesAndEmitsOneCameraPerSensorAndView) {
  const testbed::ScenePreset p = testbed::LoadPreset(kPreset);
  ASSERT_EQ(p.camera.rig_sensors.size(), 2u);
  const testbed::ModelLibrary lib = testbed::ModelLibrary::Default();
  const testbed::Scene s = testbed::GenerateScene(p, lib, 42);
  ASSERT_EQ(s.cameras.size(), 2u * p.frames_per_scene);
  EXPECT_EQ(s.cameras[0].name, "view0_depth");
  EXPECT_EQ(s.cameras[0].sensor, "kinect_v1");
  EXPECT_EQ(s.cameras[1].name, "view0_rgb");
  EXPECT_EQ(s.cameras[1].sensor, "ideal");
  EXPECT_EQ(s.cameras[3].name, "view1_rgb");
  // The RGB camera sits 2.5 cm along the depth camera's x axis, same orientation.
  const Eigen::Isometry3d depth_from_rgb = s.cameras[0].world_from_cam.inverse() * s.cameras[1].world_from_cam;
  EXPECT_NEAR((depth_from_rgb.translation() - Eigen::Vector3d(0.025, 0, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((depth_from_rgb.linear() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);

  // Strict parsing: "sensor" next to "rig_sensors", duplicate / bad names, unknown keys.
  const std::string base = ReadFile(kPreset);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = base;
    const auto at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
  };
  EXPECT_THROW(testbed::ParsePreset(replaced("\"look_at_jitter\"", "\"sensor\": \"ideal\", \"look_at_jitter\""), "x"),
               testbed::SceneError);
  EXPECT_THROW(testbed::ParsePreset(replaced("\"name\": \"rgb\"", "\"name\": \"depth\""), "x"),
               testbed::SceneError);
  EXPECT_THROW(testbed::ParsePreset(replaced("\"name\": \"rgb\"", "\"name\": \"RGB/1\""), "x"),
               testbed::SceneError);
  EXPECT_THROW(testbed::ParsePreset(replaced("\"name\": \"rgb\"", "\"name\": \"rgb\", \"baseline\": 1"), "x"),
               testbed::SceneError);
  EXPECT_THROW(testbed::ParsePreset(replaced("\"rig_sensors\": [", "\"rig_sensors\": [], \"x\": ["), "x"),
               testbed::SceneError);
}

TEST(RigCli, GenerateWritesOneSplitPerSensor) {
  const fs::path d = TempDir("gen");
  const fs::path out = d / "rig";
  const Result r = RunTestbed("generate --preset " + kPreset + " --scenes 2 --seed 11 --out " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(out / "camera_depth.json"));
  EXPECT_TRUE(fs::exists(out / "camera_rgb.json"));
  EXPECT_FALSE(fs::exists(out / "test"));

  const testbed::BopReader reader(out);
  EXPECT_EQ(reader.Splits(), (std::vector<std::string>{"test_depth", "test_rgb"}));
  EXPECT_EQ(reader.Camera("depth").intrinsics.fx, 580);  // kinect_v1's own intrinsics
  EXPECT_EQ(reader.Camera("rgb").intrinsics.fx, 525);
  EXPECT_EQ(reader.Scenes("test_depth"), (std::vector<int>{0, 1}));
  EXPECT_EQ(reader.Scenes("test_rgb"), (std::vector<int>{0, 1}));

  // rgb_from_depth = cam_from_rig(rgb) * cam_from_rig(depth)^-1: translation -2.5 cm in x.
  Eigen::Isometry3d rgb_from_depth = Eigen::Isometry3d::Identity();
  rgb_from_depth.translation() = Eigen::Vector3d(-0.025, 0, 0);
  int checked = 0;
  for (int scene_id : {0, 1}) {
    const testbed::BopScene sd = reader.LoadScene("test_depth", scene_id);
    const testbed::BopScene sr = reader.LoadScene("test_rgb", scene_id);
    ASSERT_EQ(sd.ImIds(), sr.ImIds());
    ASSERT_EQ(sd.ImIds(), (std::vector<int>{0, 1}));
    for (int im_id : sd.ImIds()) {
      const testbed::BopImage& a = sd.images.at(im_id);
      const testbed::BopImage& b = sr.images.at(im_id);
      ASSERT_TRUE(a.has_world_from_cam && b.has_world_from_cam);
      // The rig extrinsic from the per-image camera poses (mm in the files: 1e-6 m).
      const Eigen::Isometry3d rd = b.world_from_cam.inverse() * a.world_from_cam;
      EXPECT_LT((rd.matrix() - rgb_from_depth.matrix()).cwiseAbs().maxCoeff(), 1e-6);
      ASSERT_EQ(a.gts.size(), b.gts.size());
      ASSERT_FALSE(a.gts.empty());
      for (std::size_t g = 0; g < a.gts.size(); ++g) {
        EXPECT_EQ(a.gts[g].obj_id, b.gts[g].obj_id);
        const Eigen::Isometry3d expect = rgb_from_depth * a.gts[g].cam_from_obj;
        EXPECT_LT((expect.matrix() - b.gts[g].cam_from_obj.matrix()).cwiseAbs().maxCoeff(), 1e-6)
            << "scene " << scene_id << " im " << im_id << " gt " << g;
        EXPECT_TRUE(a.gts[g].has_info && b.gts[g].has_info);
        for (const testbed::BopScene* s : {&sd, &sr}) {
          const cv::Mat m = reader.LoadMask(*s, im_id, static_cast<int>(g));
          const cv::Mat mv = reader.LoadMaskVisib(*s, im_id, static_cast<int>(g));
          EXPECT_EQ(m.cols, 640);
          EXPECT_EQ(mv.rows, 480);
        }
        ++checked;
      }
      EXPECT_FALSE(reader.LoadRgb(sr, im_id).empty());
      EXPECT_FALSE(reader.LoadDepth(sd, im_id).empty());
    }
  }
  EXPECT_GT(checked, 0);
  EXPECT_FALSE(reader.Targets("test_targets_bop19_depth.json").empty());
  EXPECT_FALSE(reader.Targets("test_targets_bop19_rgb.json").empty());

  // --sensor does not combine with a rig.
  const Result bad = RunTestbed("generate --preset " + kPreset + " --scenes 1 --sensor ideal --out " +
                                (d / "bad").string());
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("rig_sensors"), std::string::npos) << bad.out;
  fs::remove_all(d);
}

TEST(RigCli, ResumeAndMergeOfShardsEqualTheFullRun) {
  const fs::path d = TempDir("merge");
  const std::string common = "generate --preset " + kPreset + " --scenes 3 --seed 5 --out ";
  ASSERT_EQ(RunTestbed(common + (d / "full").string()).code, 0);
  const auto full = Snapshot(d / "full");

  // Resume: a scene missing from one split is redone (both splits rewritten identically).
  ASSERT_EQ(RunTestbed(common + (d / "resumed").string() + " --shard 0/1").code, 0);
  fs::remove_all(d / "resumed" / "test_rgb" / "000001");
  const Result again = RunTestbed(common + (d / "resumed").string());
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("1 scenes written, 2 already complete"), std::string::npos) << again.out;
  EXPECT_EQ(Snapshot(d / "resumed"), full);

  ASSERT_EQ(RunTestbed(common + (d / "s0").string() + " --shard 0/2").code, 0);
  ASSERT_EQ(RunTestbed(common + (d / "s1").string() + " --shard 1/2").code, 0);
  const Result m = RunTestbed("merge " + (d / "s0").string() + " " + (d / "s1").string() + " --out " +
                              (d / "merged").string());
  ASSERT_EQ(m.code, 0) << m.out;
  EXPECT_EQ(Snapshot(d / "merged"), full);
  fs::remove_all(d);
}
