// The point-pair-feature baselines (issue 16): parameters, a single unoccluded object
// with ideal depth found within 5 mm / 5 deg, no detection on a scene without the
// object, the PPF table cache (reused, rebuilt on a changed parameter), determinism.
#include <gtest/gtest.h>

#include <filesystem>
#include <iostream>

#include "core/random.h"
#include "detectors/detector.h"
#include "detectors/ppf/ppf_detector.h"
#include "detectors/ppf/ppf_model.h"
#include "models/primitives.h"
#include "tests/cli_test_util.h"
#include "tests/detectors/local_shape_test_util.h"

namespace testbed {
namespace {

using namespace local_shape_test;

ModelLibrary OneModel(int id) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  lib.Add(*full.Get(id));
  return lib;
}

TEST(PpfParams, BadValuesNameTheKey) {
  for (const char* name : {"ppf", "ppf_opencv"}) {
    try {
      MakeDetector(name, R"({"num_angles": 40})");
      FAIL() << "no throw";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("num_angles"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(MakeDetector("ppf", R"({"train_grid_rel": 0.1})"), std::invalid_argument);
  EXPECT_NO_THROW(MakeDetector("ppf_opencv", R"({"train_grid_rel": 0.1})"));
}

// Model tables: every sampled point lies on the mesh's box; the voting reproduces the
// pose of the model itself seen as a scene (its own samples at a known pose).
TEST(PpfModel, SelfMatchRecoversKnownPose) {
  const ModelLibrary lib = OneModel(16);
  const auto model = lib.Get(16);
  const ppf::PpfModel m = ppf::TrainPpfModel(16, model->mesh, model->info.diameter, {});
  ASSERT_GT(m.points.size(), 50u);
  const Eigen::AlignedBox3f box(model->info.min.cast<float>(), (model->info.min + model->info.size).cast<float>());
  for (const Eigen::Vector3f& p : m.points) EXPECT_LE(box.exteriorDistance(p), 1e-4f);
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  cam_from_obj.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  cam_from_obj.translation() = Eigen::Vector3d(0.05, -0.02, 0.7);
  std::vector<Eigen::Vector3f> sp, sn;
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    sp.push_back(cam_from_obj.cast<float>() * m.points[i]);
    sn.push_back(cam_from_obj.linear().cast<float>() * m.normals[i]);
  }
  const std::vector<ppf::PpfHypothesis> h = ppf::MatchPpf(m, sp, sn, {}, nullptr);
  ASSERT_FALSE(h.empty());
  EXPECT_LE((h[0].cam_from_obj.translation() - cam_from_obj.translation()).norm(), 0.1 * model->info.diameter);
  EXPECT_LE(ppf::RotationAngleDeg(h[0].cam_from_obj.linear(), cam_from_obj.linear()), 12.0);
}

// Re-scoring's silhouette check: a 6 x 4 x 1 cm plate facing the camera at 0.8 m fits
// a depth image of a wall at its front face's depth exactly (every facing point an
// inlier), but only the plate standing in front of a farther background has a depth
// edge around it; laid onto the wall it scores near 0. Pixels below the support
// height give no inliers.
TEST(PpfRescore, SilhouetteNeedsADepthEdge) {
  const Mesh plate = MakeBox(Eigen::Vector3f(0.06f, 0.04f, 0.01f));
  const double diameter = std::sqrt(0.06 * 0.06 + 0.04 * 0.04 + 0.01 * 0.01);
  const ppf::PpfModel m = ppf::TrainPpfModel(1, plate, diameter, {});
  CameraIntrinsics k;
  k.fx = k.fy = 600;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0, 0, 0.8);  // front face (z = -5 mm) at 0.795 m
  const std::size_t n = static_cast<std::size_t>(k.width) * k.height;
  std::vector<float> wall(n, 0.795f), step(n, 1.2f);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u)
      if (std::abs((u - k.cx) / k.fx * 0.795) < 0.03 && std::abs((v - k.cy) / k.fy * 0.795) < 0.02)
        step[static_cast<std::size_t>(v) * k.width + u] = 0.795f;
  const double tau = 0.03 * diameter;
  const ppf::RescoreResult on_wall = ppf::Rescore(m, pose, wall, {}, k, tau, 25, {}, 0, true);
  const ppf::RescoreResult in_front = ppf::Rescore(m, pose, step, {}, k, tau, 25, {}, 0, true);
  const ppf::RescoreResult no_check = ppf::Rescore(m, pose, wall, {}, k, tau, 25, {}, 0, false);
  EXPECT_GT(no_check.score, 0.9);
  EXPECT_GT(in_front.score, 0.9);
  EXPECT_GT(in_front.boundary_ok, 10);
  EXPECT_EQ(in_front.boundary_bad, 0);
  EXPECT_LT(on_wall.score, 0.1);
  EXPECT_GT(on_wall.boundary_bad, 10);
  // The wall as the support plane (heights below the margin): no inliers on it, and its
  // silhouette cells are no evidence either way.
  const std::vector<float> low(n, 0.001f);
  const ppf::RescoreResult on_table = ppf::Rescore(m, pose, wall, {}, k, tau, 25, low, 0.005, true);
  EXPECT_EQ(on_table.inliers, 0);
  EXPECT_EQ(on_table.boundary_ok + on_table.boundary_bad, 0);
}

Capture RenderOne(const ModelLibrary& lib, int id, double yaw, double el, double az, int im_id, Scene* scene_out) {
  const auto model = lib.Get(id);
  const Scene s = TableScene({Upright(id, 0, 0, yaw)}, el, az, Eigen::Vector3d(0, 0, 0.5 * model->info.size.z()));
  Renderer renderer(lib);
  renderer.SetScene(s);
  const Frame f = renderer.Render(s.cameras[0], RenderOptions());
  if (scene_out) *scene_out = s;
  return Capture::FromSensorImage(1, im_id, f.image);
}

Capture RenderEmpty(const ModelLibrary& lib, double el, double az) {
  const Scene s = TableScene({}, el, az, Eigen::Vector3d(0, 0, 0.02));
  Renderer renderer(lib);
  renderer.SetScene(s);
  return Capture::FromSensorImage(1, 9, renderer.Render(s.cameras[0], RenderOptions()).image);
}

void ExpectSingleObject(const std::string& name, const std::string& params, double max_t_m, double max_deg) {
  const ModelLibrary lib = OneModel(16);
  TrainingRenderOptions ro;
  ro.cache_root = cli_test::MakeTempRoot(name + "_single");
  TrainingRenderer trainer(lib, ro);
  auto det = MakeDetector(name, params);
  det->Train(lib, trainer);
  RandomStream rng(20261217);
  for (int trial = 0; trial < 2; ++trial) {
    const double yaw = rng.Uniform(0, 360), el = rng.Uniform(25, 50), az = rng.Uniform(-90, 90);
    Scene s;
    const Detections d = det->Detect(RenderOne(lib, 16, yaw, el, az, trial, &s));
    ASSERT_EQ(d.detections.size(), 1u) << name << " trial " << trial;
    const Detection& x = d.detections[0];
    ASSERT_TRUE(x.cam_from_obj.has_value());
    const Eigen::Isometry3d gt = CamFromObj(s, 0);
    EXPECT_EQ(x.obj_id, 16);
    EXPECT_LE((x.cam_from_obj->translation() - gt.translation()).norm(), max_t_m) << name << " yaw " << yaw << " el " << el;
    EXPECT_LE(RotationErrorDeg(x.cam_from_obj->linear(), gt.linear()), max_deg) << name << " yaw " << yaw << " el " << el;
  }
  const std::string stats = det->StatisticsJson();
  EXPECT_NE(stats.find("\"mean_time_vote_s\""), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"calls\": 2"), std::string::npos) << stats;
}

TEST(PpfDetector, SingleUnoccludedObjectWithin5mm5deg) {
  ExpectSingleObject("ppf", R"({"threads": 2})", 0.005, 5.0);
}

TEST(PpfOpencvDetector, SingleUnoccludedObjectWithin5mm5deg) {
  ExpectSingleObject("ppf_opencv", R"({"threads": 2})", 0.005, 5.0);
}

// The bracket's detector on a table with a soup can only, and on the empty table:
// nothing above the default score threshold.
TEST(PpfDetector, SceneWithoutTheObjectGivesNoDetection) {
  const ModelLibrary lib = OneModel(16);
  const ModelLibrary both = [] {
    const ModelLibrary full = ModelLibrary::Builtin();
    ModelLibrary l;
    l.Add(*full.Get(16));
    l.Add(*full.Get(5));
    return l;
  }();
  TrainingRenderOptions ro;
  ro.cache_root = cli_test::MakeTempRoot("ppf_empty");
  TrainingRenderer trainer(lib, ro);
  for (const char* name : {"ppf", "ppf_opencv"}) {
    auto det = MakeDetector(name, R"({"threads": 2})");
    det->Train(lib, trainer);
    for (int trial = 0; trial < 2; ++trial) {
      const Detections d = det->Detect(trial == 0 ? RenderOne(both, 5, 40.0, 35, -30, trial, nullptr) : RenderEmpty(both, 40, 20));
      for (const Detection& x : d.detections) ADD_FAILURE() << name << " trial " << trial << " score " << x.score;
    }
  }
}

TEST(PpfDetector, CacheIsReusedAndRebuiltOnChangedParameter) {
  const ModelLibrary lib = OneModel(12);
  TrainingRenderOptions ro;
  ro.cache_root = cli_test::MakeTempRoot("ppf_cache");
  TrainingRenderer trainer(lib, ro);
  PpfDetector a(ParseDetectorParams("ppf", R"({"threads": 2})"), false);
  a.Train(lib, trainer);
  EXPECT_EQ(a.LastTrain().loaded_from_cache, 0);
  ASSERT_EQ(a.LastTrain().cache_files.size(), 1u);
  EXPECT_TRUE(std::filesystem::exists(a.LastTrain().cache_files[0]));
  PpfDetector b(ParseDetectorParams("ppf", R"({"threads": 1})"), false);
  b.Train(lib, trainer);
  EXPECT_EQ(b.LastTrain().loaded_from_cache, 1);
  EXPECT_EQ(b.LastTrain().cache_files, a.LastTrain().cache_files);
  EXPECT_EQ(b.LastTrain().pairs, a.LastTrain().pairs);
  PpfDetector c(ParseDetectorParams("ppf", R"({"distance_rel": 0.06})"), false);
  c.Train(lib, trainer);
  EXPECT_EQ(c.LastTrain().loaded_from_cache, 0);
  EXPECT_NE(c.LastTrain().cache_files, a.LastTrain().cache_files);
  // Same detections from the cached and the fresh table, threads 1 and 2.
  const Capture cap = RenderOne(lib, 12, 30, 40, 10, 0, nullptr);
  const Detections da = a.Detect(cap), db = b.Detect(cap);
  ASSERT_EQ(da.detections.size(), db.detections.size());
  for (std::size_t i = 0; i < da.detections.size(); ++i) {
    EXPECT_EQ(da.detections[i].score, db.detections[i].score);
    EXPECT_TRUE(da.detections[i].cam_from_obj->isApprox(*db.detections[i].cam_from_obj, 0));
  }
}

}  // namespace
}  // namespace testbed
