// TOD recognition (paper 003): known-pose recovery, empty scenes, disjoint inlier sets of
// one object's guesses, determinism. Training views come from the TrainingRenderer
// ("renderer" poses, few views) so the suite stays fast.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <set>
#include <unistd.h>

#include "detectors/detector.h"
#include "detectors/run_detector.h"
#include "detectors/tod/modelbase.h"
#include "detectors/tod/recognition.h"
#include "detectors/tod/tod_detector.h"
#include "models/model_library.h"
#include "core/random.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

std::filesystem::path TestCacheRoot() {
  return std::filesystem::temp_directory_path() / ("tod_recognition_test_cache_" + std::to_string(::getpid()));
}

ModelLibrary Groceries() {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : {1, 2, 3, 4}) lib.Add(*full.Get(id));
  return lib;
}

// A table scene with the given instances, camera at `distance` / `elevation_deg` /
// `azimuth_deg` looking at `target`.
Scene TableScene(const std::vector<ObjectInstance>& instances, double distance, double elevation_deg,
                 double azimuth_deg, const Eigen::Vector3d& target) {
  Scene s;
  s.name = "tod_test";
  s.instances = instances;
  s.support.enabled = true;
  s.support.texture = "wood";
  s.ambient = 0.35;
  Light l;
  l.direction = Eigen::Vector3d(0.3, 0.2, -1.0).normalized();
  l.intensity = 0.6;
  s.lights = {l};
  CameraSpec cam;
  cam.name = "cam0";
  const double el = elevation_deg * M_PI / 180, az = azimuth_deg * M_PI / 180;
  const Eigen::Vector3d eye =
      target + distance * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  cam.world_from_cam = LookAt(eye, target);
  s.cameras = {cam};
  return s;
}

ObjectInstance Upright(int obj_id, double x, double y, double yaw_deg) {
  ObjectInstance in;
  in.obj_id = obj_id;
  in.world_from_obj = Eigen::Isometry3d::Identity();
  in.world_from_obj.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  in.world_from_obj.translation() = Eigen::Vector3d(x, y, 0);
  return in;
}

double RotationErrorDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / M_PI;
}

class TodRecognition : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lib_ = new ModelLibrary(Groceries());
    TrainingRenderOptions o;
    o.cache_root = TestCacheRoot();
    trainer_ = new TrainingRenderer(*lib_, o);
    detector_ = MakeDetector("tod", R"({"poses": "renderer", "views": 24})").release();
    detector_->Train(*lib_, *trainer_);
    // Same modelbase (cache hit: all_guesses does not shape it), every accepted guess.
    all_ = MakeDetector("tod", R"({"poses": "renderer", "views": 24, "all_guesses": true})").release();
    all_->Train(*lib_, *trainer_);
    renderer_ = new Renderer(*lib_);
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete detector_;
    delete all_;
    delete trainer_;
    delete lib_;
    std::filesystem::remove_all(TestCacheRoot());
  }
  static Capture Render(const Scene& s, int scene_id) {
    renderer_->SetScene(s);
    RenderOptions ro;
    const Frame f = renderer_->Render(s.cameras[0], ro);
    return Capture::FromSensorImage(scene_id, 0, f.image);
  }
  static Eigen::Isometry3d CamFromObj(const Scene& s, int k) {
    return s.cameras[0].world_from_cam.inverse() * s.instances[static_cast<size_t>(k)].world_from_obj;
  }

  static ModelLibrary* lib_;
  static TrainingRenderer* trainer_;
  static Detector* detector_;
  static Detector* all_;
  static Renderer* renderer_;
};
ModelLibrary* TodRecognition::lib_ = nullptr;
TrainingRenderer* TodRecognition::trainer_ = nullptr;
Detector* TodRecognition::detector_ = nullptr;
Detector* TodRecognition::all_ = nullptr;
Renderer* TodRecognition::renderer_ = nullptr;

TEST_F(TodRecognition, ModelbaseHasFeaturesOnTheModels) {
  const auto& tod = static_cast<const TodDetector&>(*detector_);
  const TodModelbaseStats& mb = tod.ModelbaseStats();
  ASSERT_EQ(mb.objects.size(), 4u);
  for (const TodObjectStats& o : mb.objects) {
    EXPECT_EQ(o.views, 24);
    EXPECT_GT(o.mean_features_per_view, 50) << "obj " << o.obj_id;
  }
}

// Property over random poses: one object on a table at a known pose (0.9-1.1 m, the
// presets' range) is found within 1 cm and 5 degrees, as the scene's one guess.
void ExpectKnownPoses(const Detector& detector, const ModelLibrary& lib,
                      const std::function<Capture(const Scene&, int)>& render, const std::string& label) {
  SCOPED_TRACE(label);
  RandomStream rng(20261215);
  int trials = 0;
  for (int obj_id : {1, 2, 3, 4}) {
    const double yaw = rng.Uniform(0, 360), x = rng.Uniform(-0.05, 0.05), y = rng.Uniform(-0.05, 0.05);
    const double dist = rng.Uniform(0.9, 1.1), el = rng.Uniform(28, 45);
    const auto model = lib.Get(obj_id);
    const Eigen::Vector3d target(x, y, 0.5 * model->info.size.z());
    const Scene s = TableScene({Upright(obj_id, x, y, yaw)}, dist, el, 0, target);
    const Capture c = render(s, 100 + obj_id);
    const Detections d = detector.Detect(c);
    ASSERT_FALSE(d.detections.empty()) << "obj " << obj_id;
    const Detection& best = d.detections[0];
    EXPECT_EQ(best.obj_id, obj_id);
    ASSERT_TRUE(best.cam_from_obj.has_value());
    const Eigen::Isometry3d gt = s.cameras[0].world_from_cam.inverse() * s.instances[0].world_from_obj;
    const double et = (best.cam_from_obj->translation() - gt.translation()).norm();
    const double er = RotationErrorDeg(best.cam_from_obj->linear(), gt.linear());
    EXPECT_LT(et, 0.01) << "obj " << obj_id << " yaw " << yaw;
    EXPECT_LT(er, 5.0) << "obj " << obj_id << " yaw " << yaw;
    EXPECT_GE(best.score, 10);
    ++trials;
  }
  EXPECT_EQ(trials, 4);
}

TEST_F(TodRecognition, OneObjectAtKnownPose) { ExpectKnownPoses(*detector_, *lib_, Render, "lsh"); }

// The same with OpenCV's FLANN multi-probe LSH (matcher flann_lsh, same lsh_* params).
TEST_F(TodRecognition, OneObjectAtKnownPoseFlannLsh) {
  auto flann = MakeDetector("tod", R"({"poses": "renderer", "views": 24, "matcher": "flann_lsh"})");
  flann->Train(*lib_, *trainer_);
  EXPECT_TRUE(static_cast<const TodDetector&>(*flann).ModelbaseStats().loaded_from_cache);
  ExpectKnownPoses(*flann, *lib_, Render, "flann_lsh");
}

// flann_lsh: one Detect call gives the same result on 1 and 2 threads (matching chunks,
// per-object RANSAC), and the FLANN index build is seeded (a second detector agrees).
TEST_F(TodRecognition, FlannLshThreadIndependent) {
  const Scene s = TableScene({Upright(1, -0.12, 0, 30), Upright(2, 0.0, 0.03, 100), Upright(4, 0.12, 0, 200)}, 1.0,
                             35, 20, Eigen::Vector3d(0, 0, 0.1));
  const Capture c = Render(s, 410);
  std::vector<Detections> runs;
  std::vector<TodRecognitionStats> stats;
  for (const char* params : {R"({"poses": "renderer", "views": 24, "matcher": "flann_lsh", "threads": 1})",
                             R"({"poses": "renderer", "views": 24, "matcher": "flann_lsh", "threads": 2})",
                             R"({"poses": "renderer", "views": 24, "matcher": "flann_lsh", "threads": 2})"}) {
    auto det = MakeDetector("tod", params);
    det->Train(*lib_, *trainer_);
    TodRecognitionStats st;
    runs.push_back(static_cast<const TodDetector&>(*det).DetectWithStats(c, &st));
    stats.push_back(st);
  }
  ASSERT_FALSE(runs[0].detections.empty());
  EXPECT_GT(stats[0].detect_correspondences, 0);
  for (size_t r = 1; r < runs.size(); ++r) {
    EXPECT_EQ(stats[r].detect_correspondences, stats[0].detect_correspondences) << "run " << r;
    EXPECT_EQ(stats[r].refine_correspondences, stats[0].refine_correspondences) << "run " << r;
    ASSERT_EQ(runs[r].detections.size(), runs[0].detections.size()) << "run " << r;
    for (size_t i = 0; i < runs[0].detections.size(); ++i) {
      EXPECT_EQ(runs[r].detections[i].obj_id, runs[0].detections[i].obj_id) << "run " << r;
      EXPECT_EQ(runs[r].detections[i].score, runs[0].detections[i].score) << "run " << r;
      EXPECT_TRUE(runs[r].detections[i].cam_from_obj->isApprox(*runs[0].detections[i].cam_from_obj, 0)) << "run " << r;
    }
  }
}

TEST_F(TodRecognition, EmptySceneHasNoGuessAboveAcceptThreshold) {
  for (int k = 0; k < 2; ++k) {
    const Scene s = TableScene({}, 1.0, 30 + 10 * k, 40.0 * k, Eigen::Vector3d(0, 0, 0));
    const Capture c = Render(s, 200 + k);
    EXPECT_TRUE(static_cast<const TodDetector&>(*all_).ModelbaseStats().loaded_from_cache);
    const Detections d = all_->Detect(c);  // every accepted guess
    for (const Detection& x : d.detections) {
      EXPECT_LT(x.score, 10) << "guess of obj " << x.obj_id << " on an empty table";
    }
    EXPECT_TRUE(d.detections.empty());
  }
}

// Two instances of one object: the RANSAC calls of that object yield guesses whose
// inlier sets never share a correspondence (detection and refinement stage).
TEST_F(TodRecognition, GuessesOfOneObjectHaveDisjointInlierSets) {
  TrainingRenderOptions o;
  TrainingRenderer tr(*lib_, o);
  tod::OrbOptions orb;
  tod::Modelbase mb;
  mb.objects.push_back(tod::BuildObjectModel(3, tod::LearnedViewsFromTraining(tr.Turntable(3, 24, 35, 1.0)), orb, 1.0));
  tod::RecognitionOptions ro;  // thesis values; projection errors for 1280 px, scaled below
  ro.all_guesses = true;
  ro.detect_match.lsh_multi_probe = ro.refine_match.lsh_multi_probe = 1;
  tod::Recognizer rec(std::move(mb), ro);
  const Scene s = TableScene({Upright(3, -0.09, 0, 10), Upright(3, 0.09, 0.02, -20)}, 1.0, 35, 0,
                             Eigen::Vector3d(0, 0, 0.1));
  const Capture c = Render(s, 300);
  const tod::RecognitionResult r = rec.Recognize(c.Image().color, c.Image().intrinsics, orb, 7, 640.0 / 1280.0);
  ASSERT_GE(r.initial_guesses.size(), 2u) << "two instances, expected two guesses";
  std::set<int> used;
  for (const tod::Guess& g : r.initial_guesses) {
    EXPECT_GE(g.NumInliers(), ro.detect_pose.min_inliers);
    for (int i : g.inliers) EXPECT_TRUE(used.insert(i).second) << "correspondence " << i << " in two guesses";
  }
  ASSERT_GE(r.accepted.size(), 1u);
  std::set<int> used_refined;
  for (const tod::Guess& g : r.accepted) {
    for (int i : g.inliers) EXPECT_TRUE(used_refined.insert(i).second) << "refined correspondence " << i;
  }
  // The scene's guess is one of the two instances, within 3 cm. (With duplicates the
  // injective mapping splits the correspondences between them, thesis 4.3.2; the second
  // instance is not always localised.)
  double best = 1e9;
  for (int k = 0; k < 2; ++k)
    best = std::min(best, (r.accepted[0].cam_from_obj.translation() - CamFromObj(s, k).translation()).norm());
  EXPECT_LT(best, 0.03);
  // Injective mapping: no model feature appears twice among the correspondences.
  std::set<std::pair<int, int>> model_used;
  for (const tod::Correspondence& x : r.detect_correspondences)
    EXPECT_TRUE(model_used.insert({x.object, x.model}).second);
}

TEST_F(TodRecognition, DeterministicAndThreadIndependent) {
  const Scene s = TableScene({Upright(1, -0.12, 0, 30), Upright(2, 0.0, 0.03, 100), Upright(4, 0.12, 0, 200)}, 1.0,
                             35, 20, Eigen::Vector3d(0, 0, 0.1));
  const Capture c = Render(s, 400);
  const Detections a = detector_->Detect(c);
  std::vector<Capture> many(4, c);
  const std::vector<TimedDetections> b = DetectAll(*detector_, many, 2);
  ASSERT_FALSE(a.detections.empty());
  // Threads inside one Detect call (per-object RANSAC, matching chunks) do not change it.
  for (const char* params : {R"({"poses": "renderer", "views": 24, "threads": 1})",
                             R"({"poses": "renderer", "views": 24, "threads": 3})"}) {
    auto other = MakeDetector("tod", params);
    other->Train(*lib_, *trainer_);
    const Detections x = other->Detect(c);
    ASSERT_EQ(x.detections.size(), a.detections.size()) << params;
    for (size_t i = 0; i < a.detections.size(); ++i) {
      EXPECT_EQ(x.detections[i].obj_id, a.detections[i].obj_id) << params;
      EXPECT_EQ(x.detections[i].score, a.detections[i].score) << params;
      EXPECT_TRUE(x.detections[i].cam_from_obj->isApprox(*a.detections[i].cam_from_obj, 0)) << params;
    }
  }
  for (const TimedDetections& x : b) {
    ASSERT_EQ(x.detections.detections.size(), a.detections.size());
    for (size_t i = 0; i < a.detections.size(); ++i) {
      EXPECT_EQ(x.detections.detections[i].obj_id, a.detections[i].obj_id);
      EXPECT_EQ(x.detections.detections[i].score, a.detections[i].score);
      EXPECT_TRUE(x.detections.detections[i].cam_from_obj->isApprox(*a.detections[i].cam_from_obj, 0));
    }
  }
}

}  // namespace
}  // namespace testbed

namespace testbed {
namespace {

// Paper 003 compares feature extractors: the same pipeline on SIFT (float descriptors,
// FLANN KD-tree matching) recovers one object at a known pose within 1 cm / 5 deg.
TEST(TodSift, OneObjectAtKnownPose) {
  const std::filesystem::path cache =
      std::filesystem::temp_directory_path() / ("tod_sift_test_cache_" + std::to_string(::getpid()));
  const ModelLibrary lib = Groceries();
  TrainingRenderOptions o;
  o.cache_root = cache;
  TrainingRenderer trainer(lib, o);
  auto det = MakeDetector("tod", R"({"poses": "renderer", "views": 24, "features": "sift", "matcher": "kdtree"})");
  det->Train(lib, trainer);
  const auto& tod = static_cast<const TodDetector&>(*det);
  ASSERT_EQ(tod.ModelbaseStats().objects.size(), 4u);
  EXPECT_FALSE(tod.ModelbaseStats().loaded_from_cache);
  // The ORB modelbase of the same views has another cache key (the key names the extractor).
  auto orb = MakeDetector("tod", R"({"poses": "renderer", "views": 24})");
  orb->Train(lib, trainer);
  EXPECT_NE(static_cast<const TodDetector&>(*orb).ModelbaseStats().key, tod.ModelbaseStats().key);
  // A second SIFT detector loads the cached float modelbase.
  auto again = MakeDetector("tod", R"({"poses": "renderer", "views": 24, "features": "sift", "matcher": "bf"})");
  again->Train(lib, trainer);
  EXPECT_TRUE(static_cast<const TodDetector&>(*again).ModelbaseStats().loaded_from_cache);
  EXPECT_EQ(static_cast<const TodDetector&>(*again).ModelbaseStats().features, tod.ModelbaseStats().features);

  Renderer renderer(lib);
  RandomStream rng(20261216);
  for (int obj_id : {1, 2, 3, 4}) {
    const double yaw = rng.Uniform(0, 360), x = rng.Uniform(-0.05, 0.05), y = rng.Uniform(-0.05, 0.05);
    const double dist = rng.Uniform(0.9, 1.1), el = rng.Uniform(28, 45);
    const auto model = lib.Get(obj_id);
    const Eigen::Vector3d target(x, y, 0.5 * model->info.size.z());
    const Scene s = TableScene({Upright(obj_id, x, y, yaw)}, dist, el, 0, target);
    renderer.SetScene(s);
    const Frame f = renderer.Render(s.cameras[0], RenderOptions());
    const Capture c = Capture::FromSensorImage(500 + obj_id, 0, f.image);
    TodRecognitionStats st;
    const Detections d = static_cast<const TodDetector&>(*det).DetectWithStats(c, &st);
    EXPECT_GT(st.query_features, 50);
    EXPECT_GT(st.time_features_s, 0);
    ASSERT_FALSE(d.detections.empty()) << "obj " << obj_id;
    const Detection& best = d.detections[0];
    EXPECT_EQ(best.obj_id, obj_id);
    ASSERT_TRUE(best.cam_from_obj.has_value());
    const Eigen::Isometry3d gt = s.cameras[0].world_from_cam.inverse() * s.instances[0].world_from_obj;
    EXPECT_LT((best.cam_from_obj->translation() - gt.translation()).norm(), 0.01) << "obj " << obj_id;
    EXPECT_LT(RotationErrorDeg(best.cam_from_obj->linear(), gt.linear()), 5.0) << "obj " << obj_id;
    EXPECT_GE(best.score, 10);
  }
  const std::string summary = tod.RecognitionSummaryJson();
  EXPECT_NE(summary.find("mean_query_features"), std::string::npos) << summary;
  EXPECT_NE(summary.find("mean_time_features_s"), std::string::npos) << summary;
  EXPECT_NE(tod.StatisticsJson().find("mean_time_features_s"), std::string::npos);
  std::filesystem::remove_all(cache);
}

// FeatureIndex "flann_lsh" (cvflann::LshIndex) on random binary descriptors: the k-NN
// lists over several query chunks are identical for 1 and 2 threads and for a second
// index of the same seed; a query equal to a train row finds it at distance 0; float
// descriptors are refused.
TEST(TodFeatureIndex, FlannLshDeterministicAndThreadIndependent) {
  RandomStream rng(77);
  cv::Mat train(3000, 32, CV_8U), query(700, 32, CV_8U);  // 700 rows: three 256-row chunks
  for (int r = 0; r < train.rows; ++r)
    for (int c = 0; c < 32; ++c) train.at<unsigned char>(r, c) = static_cast<unsigned char>(rng.UniformInt(0, 255));
  for (int r = 0; r < query.rows; ++r) {
    train.row((r * 7) % train.rows).copyTo(query.row(r));
    if (r % 2) query.at<unsigned char>(r, r % 32) ^= static_cast<unsigned char>(1u << (r % 8));  // one bit off
  }
  tod::MatchOptions o;
  o.matcher = "flann_lsh";
  o.lsh_multi_probe = 1;
  o.threads = 1;
  const tod::FeatureIndex one(train, o, 5);
  o.threads = 2;
  const tod::FeatureIndex two(train, o, 5), again(train, o, 5);
  const auto a = one.Knn(query, 3), b = two.Knn(query, 3), c = again.Knn(query, 3);
  ASSERT_EQ(a.size(), static_cast<size_t>(query.rows));
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  int exact = 0;
  for (int r = 0; r < query.rows; ++r) {
    ASSERT_FALSE(a[static_cast<size_t>(r)].empty()) << r;
    for (size_t j = 1; j < a[static_cast<size_t>(r)].size(); ++j)
      EXPECT_LE(a[static_cast<size_t>(r)][j - 1].second, a[static_cast<size_t>(r)][j].second);
    if (r % 2 == 0) {
      EXPECT_EQ(a[static_cast<size_t>(r)][0], std::make_pair((r * 7) % train.rows, 0.0f)) << r;
      ++exact;
    } else {
      EXPECT_LE(a[static_cast<size_t>(r)][0].second, 1.0f) << r;  // the one-bit neighbour (multi-probe 1)
    }
  }
  EXPECT_EQ(exact, 350);
  cv::Mat sift(10, 128, CV_32F, cv::Scalar(0.5));
  EXPECT_THROW(tod::FeatureIndex(sift, o, 5), std::invalid_argument);
}

// Construction is the validity test of a parameter set: inconsistent combinations throw
// std::invalid_argument with a one-line message naming the keys.
TEST(TodParams, InconsistentCombinationsThrow) {
  struct Case {
    const char* params;
    std::vector<std::string> keys;
  };
  const std::vector<Case> bad = {
      {R"({"features": "sift", "matcher": "lsh"})", {"features", "matcher"}},
      {R"({"features": "sift"})", {"features", "matcher"}},  // default matcher lsh
      {R"({"features": "orb", "matcher": "kdtree"})", {"features", "matcher"}},
      {R"({"features": "sift", "matcher": "flann_lsh"})", {"features", "matcher"}},
      {R"({"features": "surf"})", {"features"}},
      {R"({"matcher": "annoy"})", {"matcher"}},
      {R"({"refine_min_inliers_count": 3})", {"refine_min_inliers_count"}},
      {R"({"detect_min_inliers_count": 2})", {"detect_min_inliers_count"}},
      {R"({"detect_do_ratio_test": true, "detect_knn": 1})", {"detect_do_ratio_test", "detect_knn"}},
  };
  for (const Case& c : bad) {
    try {
      MakeDetector("tod", c.params);
      ADD_FAILURE() << "no exception for " << c.params;
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
      for (const std::string& k : c.keys) EXPECT_NE(msg.find(k), std::string::npos) << c.params << ": " << msg;
    }
  }
  for (const char* ok : {R"({"features": "sift", "matcher": "kdtree"})", R"({"features": "sift", "matcher": "bf"})",
                         R"({"features": "orb", "matcher": "bf"})", R"({"features": "orb", "matcher": "flann_lsh"})",
                         R"({})"}) {
    EXPECT_NO_THROW(MakeDetector("tod", ok)) << ok;
  }
}

}  // namespace
}  // namespace testbed
