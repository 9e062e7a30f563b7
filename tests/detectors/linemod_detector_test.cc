// OpenCV LINEMOD baseline (issue 16): parameters, a single unoccluded object with ideal
// depth found within 1 cm / 10 deg, no detection without the object, template cache.
#include <gtest/gtest.h>

#include "core/random.h"
#include "detectors/detector.h"
#include "tests/cli_test_util.h"
#include "tests/detectors/local_shape_test_util.h"

namespace testbed {
namespace {

using namespace local_shape_test;

TEST(LinemodParams, BadValuesNameTheKey) {
  try {
    MakeDetector("linemod", R"({"modalities": "sift"})");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("modalities"), std::string::npos) << e.what();
  }
  try {
    MakeDetector("linemod", R"({"views": 0})");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("views"), std::string::npos) << e.what();
  }
}

Capture Render(const ModelLibrary& lib, const std::vector<ObjectInstance>& in, double el, double az, double z,
               int im_id, Scene* out) {
  const Scene s = TableScene(in, el, az, Eigen::Vector3d(0, 0, z));
  Renderer renderer(lib);
  renderer.SetScene(s);
  if (out) *out = s;
  return Capture::FromSensorImage(1, im_id, renderer.Render(s.cameras[0], RenderOptions()).image);
}

TEST(LinemodDetector, SingleObjectWithin1cm10degAndNothingWithoutIt) {
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib, scene_lib;
  lib.Add(*full.Get(16));
  scene_lib.Add(*full.Get(16));
  scene_lib.Add(*full.Get(5));
  TrainingRenderOptions ro;
  ro.cache_root = cli_test::MakeTempRoot("linemod_single");
  ro.intrinsics.fx = ro.intrinsics.fy = 600;  // the test scene's camera
  TrainingRenderer trainer(lib, ro);
  const std::string params = R"({"views": 120, "num_features": 30, "threads": 2})";
  auto det = MakeDetector("linemod", params);
  det->Train(lib, trainer);
  RandomStream rng(20261218);
  const double z = 0.5 * lib.Get(16)->info.size.z();
  for (int trial = 0; trial < 2; ++trial) {
    const double yaw = rng.Uniform(0, 360), el = rng.Uniform(30, 50), az = rng.Uniform(-90, 90);
    Scene s;
    const Detections d = det->Detect(Render(scene_lib, {Upright(16, 0, 0, yaw)}, el, az, z, trial, &s));
    ASSERT_EQ(d.detections.size(), 1u) << "trial " << trial << det->StatisticsJson();
    const Detection& x = d.detections[0];
    ASSERT_TRUE(x.cam_from_obj.has_value());
    const Eigen::Isometry3d gt = CamFromObj(s, 0);
    EXPECT_EQ(x.obj_id, 16);
    EXPECT_LE((x.cam_from_obj->translation() - gt.translation()).norm(), 0.01) << "yaw " << yaw << " el " << el;
    EXPECT_LE(RotationErrorDeg(x.cam_from_obj->linear(), gt.linear()), 10.0) << "yaw " << yaw << " el " << el;
  }
  // Without the object (a soup can only): nothing above the default threshold.
  const Detections none = det->Detect(Render(scene_lib, {Upright(5, 0, 0, 0)}, 40, 0, 0.05, 7, nullptr));
  for (const Detection& x : none.detections) ADD_FAILURE() << "score " << x.score;
  const std::string stats = det->StatisticsJson();
  EXPECT_NE(stats.find("\"mean_time_match_s\""), std::string::npos) << stats;
  EXPECT_NE(stats.find("\"calls\": 3"), std::string::npos) << stats;
  // A second Train with the same parameters reads the templates back.
  auto again = MakeDetector("linemod", params);
  again->Train(lib, trainer);
  EXPECT_NE(again->StatisticsJson().find("\"loaded_from_cache\": 1"), std::string::npos) << again->StatisticsJson();
  EXPECT_NE(again->StatisticsJson().find(stats.substr(stats.find("\"templates\""), 20)), std::string::npos);
}

}  // namespace
}  // namespace testbed
