// The gt-perturbed reference through the real scoring: zero noise gives AR 1.0;
// translation noise sigma gives the MSSD recall that sigma implies; misses and false
// positives move recall and precision as configured; output is deterministic.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "detectors/capture.h"
#include "detectors/detector.h"
#include "detectors/run_detector.h"
#include "eval/bop_scoring.h"
#include "eval/measures.h"
#include "core/random.h"
#include "scenes/generators.h"
#include "sim/bop_dataset.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

namespace fs = std::filesystem;

// A 2-scene x 3-image tabletop dataset at 320 x 240, written once for all tests.
const fs::path& Dataset() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("tb_gtp_" + std::to_string(getpid()));
    fs::remove_all(d);
    ScenePreset p = FindPreset("tabletop_basic");
    p.camera.intrinsics = {320, 240, 262.5, 262.5, 159.5, 119.5};
    ModelLibrary lib = ModelLibrary::Builtin();
    BopWriter w(d);
    w.WriteCamera(p.camera.intrinsics, 0.1);
    w.WriteModels(lib, p.objects);
    Renderer r(lib);
    std::vector<BopTarget> targets;
    for (int i = 0; i < 2; ++i) {
      const Scene s = GenerateScene(p, lib, SceneSeed(1, i));
      r.SetScene(s);
      SceneWriter sw = w.BeginScene("test", i);
      for (std::size_t k = 0; k < s.cameras.size(); ++k)
        sw.AddFrame(static_cast<int>(k), r.Render(s.cameras[k], RenderOptions{}), s);
      for (const BopTarget& t : sw.Finish()) targets.push_back(t);
    }
    w.WriteTargets(targets);
    return d;
  }();
  return dir;
}

std::vector<PoseEstimate> RunGtPerturbed(const std::string& params, std::vector<Detection2d>* boxes = nullptr,
                              int threads = 2) {
  BopReader reader(Dataset());
  auto oracle = std::make_shared<GroundTruthOracle>(GroundTruthOracle::FromBop(reader, "test"));
  auto det = MakeReferenceDetector("gt-perturbed", params, oracle);
  std::vector<PoseEstimate> out;
  for (int s : reader.Scenes("test")) {
    const BopScene scene = reader.LoadScene("test", s);
    std::vector<Capture> caps;
    for (int im : scene.ImIds()) caps.push_back(Capture::FromBop(reader, scene, im));
    const auto dets = DetectAll(*det, caps, threads);
    for (std::size_t k = 0; k < caps.size(); ++k) {
      for (const Detection& d : dets[k].detections.detections) {
        PoseEstimate e;
        e.scene_id = caps[k].SceneId();
        e.im_id = caps[k].ImId();
        e.obj_id = d.obj_id;
        e.score = d.score;
        e.cam_from_obj = *d.cam_from_obj;
        e.time_s = 0.01;
        out.push_back(e);
        if (boxes && d.box) {
          Detection2d b;
          b.scene_id = e.scene_id;
          b.image_id = e.im_id;
          b.category_id = e.obj_id;
          b.score = e.score;
          b.bbox = *d.box;
          boxes->push_back(b);
        }
      }
    }
  }
  return out;
}

TEST(GtPerturbed, ZeroNoiseGivesAverageRecallOne) {
  std::vector<Detection2d> boxes;
  const auto ests = RunGtPerturbed("{}", &boxes);
  BopReader reader(Dataset());
  const Bop19Scores s = ScoreBop19(reader, "test", ests);
  EXPECT_GT(s.targets, 20);
  EXPECT_NEAR(s.bop19_average_recall, 1.0, 1e-9) << s.BriefReport();
  EXPECT_NEAR(s.bop19_average_recall_vsd, 1.0, 1e-9);
  const MeasureScores m = ComputeMeasures(reader, "test", ests, &boxes);
  EXPECT_NEAR(m.recall, 1.0, 1e-9);
  EXPECT_NEAR(m.precision, 1.0, 1e-9);
  EXPECT_NEAR(m.recognition_rate, 1.0, 1e-9);
  EXPECT_NEAR(m.pose_1cm_10deg_rate, 1.0, 1e-9);
  EXPECT_NEAR(m.success_rate, 1.0, 1e-9);
  EXPECT_NEAR(m.guess_score, 1.0, 1e-9);
  ASSERT_TRUE(m.detection_rate.has_value());
  EXPECT_NEAR(*m.detection_rate, 1.0, 1e-9);
  EXPECT_NEAR(*m.fppi, 0.0, 1e-9);
}

// P(|n| < x) for n ~ N(0, sigma^2 I_3): the chi distribution with 3 degrees of freedom.
double Chi3Cdf(double x_over_sigma) {
  const double x = x_over_sigma;
  return std::erf(x / std::sqrt(2.0)) - std::sqrt(2.0 / M_PI) * x * std::exp(-x * x / 2);
}

TEST(GtPerturbed, TranslationNoiseGivesTheImpliedMssdRecall) {
  const double sigma = 0.01;
  const auto ests = RunGtPerturbed(R"({"trans_noise_m": 0.01, "seed": 5})");
  BopReader reader(Dataset());
  Bop19Options o;
  o.compute_vsd = false;
  const Bop19Scores s = ScoreBop19(reader, "test", ests, o);
  // Pure translation error e = |n|: MSSD = e, so recall at threshold th x diameter is
  // P(|n| < th d) = Chi3Cdf(th d / sigma), averaged over the valid GTs' objects.
  const auto info = reader.ModelsInfo();
  double expected = 0;
  int n = 0;
  for (const BopTarget& t : reader.Targets()) {
    for (int k = 0; k < t.inst_count; ++k, ++n) {
      double r = 0;
      for (double th : o.mssd_thresholds) r += Chi3Cdf(th * info.at(t.obj_id).diameter / sigma);
      expected += r / o.mssd_thresholds.size();
    }
  }
  expected /= n;
  EXPECT_GT(expected, 0.3);
  EXPECT_LT(expected, 0.95);
  EXPECT_NEAR(s.bop19_average_recall_mssd, expected, 0.1) << s.BriefReport();
  EXPECT_LT(s.bop19_average_recall_mssd, 0.99);
  // Paper 000's 1 cm / 10 deg (no rotation error): P(|n| < 1 cm) = Chi3Cdf(1) = 0.20, and
  // the 5 mm / 7.5 deg recognition rate Chi3Cdf(0.5) = 0.03 below it.
  const MeasureScores m = ComputeMeasures(reader, "test", ests, nullptr);
  EXPECT_NEAR(m.pose_1cm_10deg_rate, Chi3Cdf(1.0), 0.12);
  EXPECT_LT(m.recognition_rate, m.pose_1cm_10deg_rate);
}

TEST(GtPerturbed, MissesAndFalsePositivesMoveRecallAndPrecision) {
  BopReader reader(Dataset());
  const auto ests = RunGtPerturbed(R"({"miss_rate": 0.5, "false_positives_per_image": 4, "seed": 2})");
  const MeasureScores m = ComputeMeasures(reader, "test", ests, nullptr);
  EXPECT_GT(m.recall, 0.25);
  EXPECT_LT(m.recall, 0.75);
  // ~4 valid GTs and 4 FPs per image: precision well below 1.
  EXPECT_LT(m.precision, 0.8);
  EXPECT_GT(m.precision, 0.2);
  EXPECT_FALSE(m.detection_rate.has_value());
}

TEST(GtPerturbed, DeterministicForAnyThreadCount) {
  const std::string p = R"({"trans_noise_m": 0.01, "rot_noise_deg": 3, "false_positives_per_image": 1.5, "score_noise": 0.1, "seed": 9})";
  const auto a = RunGtPerturbed(p, nullptr, 1), b = RunGtPerturbed(p, nullptr, 4);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].obj_id, b[i].obj_id);
    EXPECT_EQ(a[i].score, b[i].score);
    EXPECT_TRUE(a[i].cam_from_obj.matrix() == b[i].cam_from_obj.matrix());
  }
  const auto c = RunGtPerturbed(R"({"trans_noise_m": 0.01, "rot_noise_deg": 3, "false_positives_per_image": 1.5, "score_noise": 0.1, "seed": 10})");
  ASSERT_FALSE(c.empty());
  EXPECT_FALSE(c[0].cam_from_obj.matrix() == a[0].cam_from_obj.matrix());
}

}  // namespace
}  // namespace testbed
