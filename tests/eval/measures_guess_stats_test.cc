// Paper 003's one-guess-per-image statistics (MeasureScores::guess_stats, SCORES.json
// "guess_stats"), computed by hand on a small rendered dataset: successes and failures with
// their mean errors, a confusion, an image without a guess, a symmetric object (the can)
// and a guess on the second instance of a duplicated object.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "eval/bop_scoring.h"
#include "eval/measures.h"
#include "tests/eval/eval_test_util.h"

namespace testbed {
namespace {

constexpr double kDeg = M_PI / 180;

// Tabletop preset text: `objects` upright at about 0.8 m, `frames` views.
std::string PresetText(const std::string& objects, int num_objects, int duplicates, int frames) {
  return R"({"name": "guess_stats", "generator": "tabletop", "objects": )" + objects +
         R"(, "num_objects": )" + std::to_string(num_objects) +
         R"(, "duplicates": )" + std::to_string(duplicates) +
         R"(, "support": {"size_x": 1.0, "size_y": 0.7},
             "placement_area": {"size_x": 0.4, "size_y": 0.3}, "min_gap": 0.02,
             "camera": {"intrinsics": {"width": 320, "height": 240, "fx": 300, "fy": 300,
                                       "cx": 159.5, "cy": 119.5},
                        "distance": 0.8, "elevation_deg": {"min": 50, "max": 60}},
             "frames_per_scene": )" + std::to_string(frames) + "}";
}

// Scene 0: tea box (3) and soup can (5), 6 views; scene 1: two tea boxes, 1 view. No
// targets file: valid GTs are those with visib_fract >= MeasureOptions::targets_visib_min.
void WriteDataset(const std::filesystem::path& root) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  Renderer renderer(lib);
  BopWriter writer(root);
  const ScenePreset scenes[] = {ParsePreset(PresetText("[3, 5]", 2, 0, 6), "a.json"),
                                ParsePreset(PresetText("[3]", 1, 1, 1), "b.json")};
  writer.WriteCamera(scenes[0].camera.intrinsics, 0.1);
  writer.WriteModels(lib, {1, 3, 5});
  for (int s = 0; s < 2; ++s) {
    const Scene scene = GenerateScene(scenes[s], lib, SceneSeed(21, s));
    renderer.SetScene(scene);
    SceneWriter sw = writer.BeginScene("test", s);
    for (std::size_t k = 0; k < scene.cameras.size(); ++k) {
      sw.AddFrame(static_cast<int>(k), renderer.Render(scene.cameras[k], RenderOptions{}), scene);
    }
    sw.Finish();
  }
}

Eigen::Isometry3d Shifted(Eigen::Isometry3d cam_from_obj, const Eigen::Vector3d& t_in_cam) {
  cam_from_obj.translation() += t_in_cam;
  return cam_from_obj;
}
// Rotated about the object's own axis through its origin (the origin does not move).
Eigen::Isometry3d Turned(const Eigen::Isometry3d& cam_from_obj, double angle_rad,
                         const Eigen::Vector3d& axis_in_obj) {
  return cam_from_obj * Eigen::AngleAxisd(angle_rad, axis_in_obj);
}

PoseEstimate Est(int scene, int im, int obj, double score, const Eigen::Isometry3d& cam_from_obj) {
  PoseEstimate e;
  e.scene_id = scene;
  e.im_id = im;
  e.obj_id = obj;
  e.score = score;
  e.cam_from_obj = cam_from_obj;
  e.time_s = 0.5;
  return e;
}

TEST(MeasuresGuessStats, ClassesAndMeanErrorsByHand) {
  const auto root = eval_test::TempDir("guess_stats");
  WriteDataset(root);
  const BopReader reader(root);
  const BopScene s0 = reader.LoadScene("test", 0), s1 = reader.LoadScene("test", 1);
  ASSERT_EQ(s0.images.size(), 6u);
  ASSERT_EQ(s1.images.size(), 1u);
  // GT of an object in an image (each visible enough to be valid).
  auto gt = [](const BopScene& s, int im, int obj, int nth = 0) {
    for (const BopGt& g : s.images.at(im).gts) {
      if (g.obj_id != obj) continue;
      EXPECT_GE(g.visib_fract, 0.1) << "im " << im << " obj " << obj;
      if (nth-- == 0) return g.cam_from_obj;
    }
    ADD_FAILURE() << "no GT " << nth << " of obj " << obj << " in im " << im;
    return Eigen::Isometry3d::Identity();
  };
  ASSERT_EQ(s1.images.at(0).gts.size(), 2u);  // one tea box and its duplicate
  const Eigen::Vector3d x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);

  std::vector<PoseEstimate> ests = {
      // im 0: success, 1 cm off; the lower-scored can estimate is not the guess.
      Est(0, 0, 3, 0.9, Shifted(gt(s0, 0, 3), 0.01 * x)),
      Est(0, 0, 5, 0.1, Shifted(gt(s0, 0, 5), 0.2 * x)),
      // im 1: the can turned 90 deg about its axis and 2 cm off: a success by its
      // continuous symmetry (315 steps of 1.14 deg: residual 0.29 deg).
      Est(0, 1, 5, 0.8, Shifted(Turned(gt(s0, 1, 5), 90 * kDeg, z), 0.02 * y)),
      // im 2: failure, 5 cm off.
      Est(0, 2, 3, 0.8, Shifted(gt(s0, 2, 3), 0.05 * z)),
      // im 3: failure, tipped 30 deg (the origin stays).
      Est(0, 3, 3, 0.8, Turned(gt(s0, 3, 3), 30 * kDeg, x)),
      // im 4: confusion: the top guess names model 1, not in the image; the exact tea box
      // estimate below it does not count.
      Est(0, 4, 1, 0.7, gt(s0, 4, 3)),
      Est(0, 4, 3, 0.5, gt(s0, 4, 3)),
      // im 5: no guess.
      // scene 1: the second tea box, turned 10 deg about its vertical axis: a success on
      // the duplicate instance.
      Est(1, 0, 3, 0.9, Turned(gt(s1, 0, 3, 1), 10 * kDeg, z)),
  };
  const MeasureScores m = ComputeMeasures(reader, "test", ests, nullptr);
  const GuessStats& g = m.guess_stats;
  EXPECT_EQ(m.images, 7);
  EXPECT_EQ(g.images, 7);
  EXPECT_EQ(g.successes, 3);
  EXPECT_EQ(g.failures, 2);
  EXPECT_EQ(g.confusions, 1);
  EXPECT_EQ(g.ignored_only, 0);
  EXPECT_EQ(g.no_guess, 1);
  EXPECT_EQ(g.no_guess_with_objects, 1);
  EXPECT_NEAR(m.success_rate, 3.0 / 7, 1e-12);
  ASSERT_TRUE(g.success_mean_trans_m && g.success_mean_rot_deg);
  EXPECT_NEAR(*g.success_mean_trans_m, (0.01 + 0.02 + 0.0) / 3, 1e-9);
  EXPECT_NEAR(*g.success_mean_rot_deg, (0.0 + 0.2857 + 10.0) / 3, 0.1);
  ASSERT_TRUE(g.failure_mean_trans_m && g.failure_mean_rot_deg);
  EXPECT_NEAR(*g.failure_mean_trans_m, (0.05 + 0.0) / 2, 1e-9);
  EXPECT_NEAR(*g.failure_mean_rot_deg, (0.0 + 30.0) / 2, 1e-6);
  EXPECT_EQ(g.guesses_by_object, (std::map<int, int>{{1, 1}, {3, 4}, {5, 1}}));
  EXPECT_EQ(g.confusions_by_object, (std::map<int, int>{{1, 1}}));

  const nlohmann::json j = nlohmann::json::parse(FormatScoresJson(Bop19Scores{}, m));
  ASSERT_TRUE(j.contains("guess_stats"));
  const nlohmann::json& gj = j["guess_stats"];
  EXPECT_EQ(gj["successes"].get<int>(), 3);
  EXPECT_EQ(gj["failures"].get<int>(), 2);
  EXPECT_EQ(gj["confusions"].get<int>(), 1);
  EXPECT_EQ(gj["no_guess"].get<int>(), 1);
  EXPECT_NEAR(gj["success_mean_trans_error_m"].get<double>(), 0.01, 1e-9);
  EXPECT_NEAR(gj["failure_mean_rot_error_deg"].get<double>(), 15.0, 1e-6);
  EXPECT_EQ(gj["confusions_by_object"]["1"].get<int>(), 1);
  EXPECT_EQ(gj["guesses_by_object"]["3"].get<int>(), 4);
  EXPECT_TRUE(j["definitions"].contains("guess_stats"));

  // Every GT ignored (visibility minimum above 1): the guesses on present objects are
  // "ignored_only", the guess on model 1 still a confusion, no means.
  MeasureOptions strict;
  strict.targets_visib_min = 1.01;
  const MeasureScores n = ComputeMeasures(reader, "test", ests, nullptr, strict);
  EXPECT_EQ(n.guess_stats.ignored_only, 5);
  EXPECT_EQ(n.guess_stats.confusions, 1);
  EXPECT_EQ(n.guess_stats.successes + n.guess_stats.failures, 0);
  EXPECT_EQ(n.guess_stats.no_guess, 1);
  EXPECT_EQ(n.guess_stats.no_guess_with_objects, 0);
  const nlohmann::json nj = nlohmann::json::parse(FormatScoresJson(Bop19Scores{}, n));
  EXPECT_FALSE(nj["guess_stats"].contains("success_mean_trans_error_m"));
  EXPECT_FALSE(nj["guess_stats"].contains("failure_mean_rot_error_deg"));
  std::filesystem::remove_all(root);
}

// Without the symmetry the same 90 deg turn of the can would be a failure: the criterion
// uses the model's symmetries (checked on the pure function the measure calls).
TEST(MeasuresGuessStats, SymmetryDecidesTheCanTurn) {
  Eigen::Isometry3d gt = Eigen::Isometry3d::Identity();
  gt.translation() = Eigen::Vector3d(0.1, -0.05, 0.8);
  const Eigen::Isometry3d est = gt * Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitZ());
  const RtError plain = MinSymmetryRtError(est, gt, {}, 0.03, M_PI / 9);
  EXPECT_NEAR(plain.rot_rad / kDeg, 90.0, 1e-9);
  std::vector<Eigen::Isometry3d> about_z;
  for (int k = 1; k < 315; ++k) about_z.emplace_back(Eigen::AngleAxisd(2 * M_PI * k / 315, Eigen::Vector3d::UnitZ()));
  const RtError sym = MinSymmetryRtError(est, gt, about_z, 0.03, M_PI / 9);
  EXPECT_NEAR(sym.rot_rad / kDeg, 0.2857, 0.001);
  EXPECT_NEAR(sym.trans_m, 0.0, 1e-12);
}

}  // namespace
}  // namespace testbed
