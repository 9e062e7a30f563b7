// Paper 003 validation measure on thesis-like scenes (section 4.1.3): 3 of the 4 grocery
// boxes upright in a row (x = -0.15, 0, +0.13 m, as the thesis placed them), random yaw,
// camera 0.9-1.1 m away at 25-50 deg elevation all around; one guess per scene, success
// within 3 cm and 20 deg; LSH vs brute force. Scenes are built here (not by the
// tod_validation preset generator) so the measure runs without the `testbed` binary.
// Prints the figures; asserts only loose floors (the targets are reported, not forced).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>

#include "detectors/detector.h"
#include "detectors/tod/tod_detector.h"
#include "models/model_library.h"
#include "core/random.h"
#include "sim/renderer.h"

namespace testbed {
namespace {

struct Case {
  Scene scene;
  std::vector<int> present;
};

Case MakeCase(const ModelLibrary& lib, std::uint64_t seed) {
  RandomStream rng(seed);
  std::vector<int> ids{1, 2, 3, 4};
  const int drop = rng.UniformInt(0, 3);
  ids.erase(ids.begin() + drop);
  for (int i = 2; i > 0; --i) std::swap(ids[static_cast<size_t>(i)], ids[static_cast<size_t>(rng.UniformInt(0, i))]);
  Case c;
  Scene& s = c.scene;
  s.name = "tod_validation_" + std::to_string(seed);
  s.support.enabled = true;
  s.ambient = rng.Uniform(0.25, 0.4);
  Light l;
  const double lel = rng.Uniform(40, 80) * M_PI / 180, laz = rng.Uniform(0, 2 * M_PI);
  l.direction = -Eigen::Vector3d(std::cos(lel) * std::cos(laz), std::cos(lel) * std::sin(laz), std::sin(lel));
  l.intensity = rng.Uniform(0.4, 0.7);
  s.lights = {l};
  const double xs[3] = {-0.15, 0.0, 0.13};
  for (int k = 0; k < 3; ++k) {
    ObjectInstance in;
    in.obj_id = ids[static_cast<size_t>(k)];
    in.world_from_obj.linear() =
        Eigen::AngleAxisd(rng.Uniform(-0.5, 0.5), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    in.world_from_obj.translation() = Eigen::Vector3d(xs[k], 0, 0);
    s.instances.push_back(in);
    c.present.push_back(in.obj_id);
  }
  CameraSpec cam;
  cam.sensor = std::getenv("TOD_SENSOR") ? std::getenv("TOD_SENSOR") : "ideal";
  cam.intrinsics.fx = cam.intrinsics.fy = 580;
  const double d = rng.Uniform(0.9, 1.1), el = rng.Uniform(25, 50) * M_PI / 180;
  const double az = (-90 + rng.Uniform(-60, 60)) * M_PI / 180;  // in front of the row
  const Eigen::Vector3d target(0, 0, 0.1);
  cam.world_from_cam =
      LookAt(target + d * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)), target);
  s.cameras = {cam};
  return c;
}

TEST(TodValidation, SuccessRateLshAndBruteForce) {
  const int n = std::getenv("TOD_SCENES") ? std::atoi(std::getenv("TOD_SCENES")) : 6;
  const std::string views = std::getenv("TOD_VIEWS") ? std::getenv("TOD_VIEWS") : "24";
  const std::string poses = std::getenv("TOD_POSES") ? std::getenv("TOD_POSES") : "renderer";
  const std::uint64_t run_seed = std::getenv("TOD_SEED") ? std::strtoull(std::getenv("TOD_SEED"), nullptr, 10) : 11;
  const ModelLibrary full = ModelLibrary::Builtin();
  ModelLibrary lib;
  for (int id : {1, 2, 3, 4}) lib.Add(*full.Get(id));
  TrainingRenderOptions to;
  to.intrinsics.fx = to.intrinsics.fy = 580;
  TrainingRenderer tr(lib, to);
  Renderer renderer(lib);
  std::vector<Case> cases;
  std::vector<Capture> caps;
  for (int i = 0; i < n; ++i) {
    cases.push_back(MakeCase(lib, SceneSeed(run_seed, static_cast<std::uint64_t>(i))));
    renderer.SetScene(cases.back().scene);
    const Frame f = renderer.Render(cases.back().scene.cameras[0], RenderOptions());
    caps.push_back(Capture::FromSensorImage(i, 0, f.image));
  }
  double rates[2] = {0, 0}, times[2] = {0, 0};
  for (int mi = 0; mi < 2; ++mi) {
    const std::string matcher = mi == 0 ? "lsh" : "bf";
    auto det = MakeDetector("tod", R"({"poses": ")" + poses + R"(", "views": )" + views + R"(, "matcher": ")" + matcher + "\"}");
    det->Train(lib, tr);
    const auto& tod = static_cast<const TodDetector&>(*det);
    if (mi == 0) std::printf("modelbase: %s\n", tod.ModelbaseStats().Json().c_str());
    int ok = 0, confusions = 0;
    std::vector<double> ts;
    for (int i = 0; i < n; ++i) {
      TodRecognitionStats st;
      const auto t0 = std::chrono::steady_clock::now();
      const Detections d = tod.DetectWithStats(caps[static_cast<size_t>(i)], &st);
      ts.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      if (d.detections.empty()) continue;
      const Detection& g = d.detections[0];
      const Case& c = cases[static_cast<size_t>(i)];
      bool found = false;
      for (size_t k = 0; k < c.present.size(); ++k) {
        if (c.present[k] != g.obj_id) continue;
        found = true;
        const Eigen::Isometry3d gt = c.scene.cameras[0].world_from_cam.inverse() * c.scene.instances[k].world_from_obj;
        const double et = (g.cam_from_obj->translation() - gt.translation()).norm();
        const double er = Eigen::AngleAxisd(g.cam_from_obj->linear().transpose() * gt.linear()).angle() * 180 / M_PI;
        if (et <= 0.03 && er <= 20) ++ok;
      }
      if (!found) ++confusions;
    }
    std::sort(ts.begin(), ts.end());
    rates[mi] = static_cast<double>(ok) / n;
    times[mi] = ts[ts.size() / 2];
    std::printf("%s: success %d/%d = %.3f, confusions %d, median %.3f s/image\nsummary %s\n", matcher.c_str(), ok, n,
                rates[mi], confusions, times[mi], tod.RecognitionSummaryJson().c_str());
  }
  EXPECT_GT(rates[0], 0.3);
  EXPECT_GT(rates[1], 0.3);
}

}  // namespace
}  // namespace testbed
