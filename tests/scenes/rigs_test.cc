// Camera rigs: paper 002's 11-view quarter sphere, turntable, smooth trajectories,
// shop-floor network, and the preset "rig" field.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "models/model_library.h"
#include "scenes/generators.h"
#include "scenes/rigs.h"

namespace testbed {
namespace {

// The camera looks at `target`: its optical axis (z) points there.
void ExpectLooksAt(const Eigen::Isometry3d& world_from_cam, const Eigen::Vector3d& target) {
  const Eigen::Vector3d dir = (target - world_from_cam.translation()).normalized();
  EXPECT_GT(world_from_cam.linear().col(2).dot(dir), 1 - 1e-9);
  EXPECT_TRUE(world_from_cam.linear().isUnitary(1e-9));
  EXPECT_NEAR(world_from_cam.linear().determinant(), 1.0, 1e-9);
}

TEST(Rigs, QuarterSphereMatchesPaper002) {
  const QuarterSphereOptions opt;  // defaults: the paper's protocol
  const auto poses = QuarterSphereRig(opt);
  ASSERT_EQ(poses.size(), 11u);
  std::set<long> seen;
  double az_min = 1e9, az_max = -1e9, el_min = 1e9, el_max = -1e9;
  const auto expected = QuarterSphereAngles(opt);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const ViewAngles a = AnglesOf(poses[k], Eigen::Vector3d::Zero());
    EXPECT_NEAR(a.distance, 0.8, 1e-12);
    EXPECT_NEAR(a.azimuth_deg, expected[k].x(), 1e-9);
    EXPECT_NEAR(a.elevation_deg, expected[k].y(), 1e-9);
    EXPECT_GE(a.azimuth_deg, -90 - 1e-9);
    EXPECT_LE(a.azimuth_deg, 90 + 1e-9);
    EXPECT_GE(a.elevation_deg, -1e-9);
    EXPECT_LE(a.elevation_deg, 45 + 1e-9);
    az_min = std::min(az_min, a.azimuth_deg);
    az_max = std::max(az_max, a.azimuth_deg);
    el_min = std::min(el_min, a.elevation_deg);
    el_max = std::max(el_max, a.elevation_deg);
    seen.insert(std::lround(a.azimuth_deg * 10) * 1000 + std::lround(a.elevation_deg * 10));
    ExpectLooksAt(poses[k], Eigen::Vector3d::Zero());
  }
  EXPECT_EQ(seen.size(), 11u);  // all distinct
  // The whole range is covered: -90..90 horizontally, 0..45 vertically.
  EXPECT_NEAR(az_min, -90, 1e-9);
  EXPECT_NEAR(az_max, 90, 1e-9);
  EXPECT_NEAR(el_min, 0, 1e-9);
  EXPECT_NEAR(el_max, 45, 1e-9);
  // Evenly spread: neighbours in a row are 36 deg apart.
  EXPECT_NEAR(expected[1].x() - expected[0].x(), 36, 1e-9);
  EXPECT_NEAR(expected[7].x() - expected[6].x(), 36, 1e-9);
}

TEST(Rigs, TurntableCirclesAtFixedDistanceAndElevation) {
  TurntableOptions opt;
  opt.views = 12;
  opt.distance_m = 1.0;
  opt.elevation_deg = 35;
  const auto poses = TurntableRig(opt);
  ASSERT_EQ(poses.size(), 12u);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const ViewAngles a = AnglesOf(poses[k], opt.target);
    EXPECT_NEAR(a.distance, 1.0, 1e-12);
    EXPECT_NEAR(a.elevation_deg, 35, 1e-9);
    const double expected_az = std::remainder(30.0 * k, 360.0);
    EXPECT_NEAR(std::remainder(a.azimuth_deg - expected_az, 360.0), 0, 1e-9);
    ExpectLooksAt(poses[k], opt.target);
  }
}

TEST(Rigs, TrajectoryIsSmoothDeterministicAndInRange) {
  for (std::uint64_t seed : {1, 2, 3, 4}) {
    TrajectoryOptions opt;
    RandomStream r1(seed), r2(seed);
    const auto a = SmoothTrajectory(r1, opt), b = SmoothTrajectory(r2, opt);
    ASSERT_EQ(a.size(), 300u);
    double max_step = 0, max_turn = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_TRUE(a[i].matrix() == b[i].matrix());
      const ViewAngles v = AnglesOf(a[i], Eigen::Vector3d::Zero());
      EXPECT_GT(v.elevation_deg, 15);  // spline may overshoot the key ranges a little
      EXPECT_LT(v.distance, 1.3);
      EXPECT_GT(v.distance, 0.4);
      if (i == 0) continue;
      max_step = std::max(max_step, (a[i].translation() - a[i - 1].translation()).norm());
      max_turn = std::max(max_turn, Eigen::AngleAxisd(a[i].linear().transpose() * a[i - 1].linear()).angle());
    }
    // 180 deg around about 0.8 m in 300 frames: about 8 mm per frame; no jumps.
    EXPECT_LT(max_step, 0.03) << seed;
    EXPECT_LT(max_turn, 3.0 * M_PI / 180) << seed;
  }
}

TEST(Rigs, ShopFloorCornersLookAtTable) {
  const ShopFloorOptions opt;
  const auto poses = ShopFloorRig(opt);
  ASSERT_EQ(poses.size(), 4u);
  std::set<std::pair<int, int>> corners;
  for (const auto& p : poses) {
    EXPECT_NEAR(std::abs(p.translation().x()), 4.0, 1e-12);
    EXPECT_NEAR(std::abs(p.translation().y()), 2.5, 1e-12);
    EXPECT_NEAR(p.translation().z(), opt.mount_height, 1e-12);
    corners.insert({p.translation().x() > 0, p.translation().y() > 0});
    ExpectLooksAt(p, Eigen::Vector3d::Zero());
  }
  EXPECT_EQ(corners.size(), 4u);
}

std::string PresetWithRig(const std::string& rig) {
  return R"({"name": "rig_test", "generator": "tabletop", "objects": [1, 2], "num_objects": 2,
    "rig": )" + rig + R"(,
    "camera": {"intrinsics": {"width": 64, "height": 48, "fx": 50, "fy": 50, "cx": 31.5, "cy": 23.5},
               "distance": 1.0, "elevation_deg": 60}})";
}

TEST(Rigs, PresetRigFieldSelectsTheRig) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  struct Case {
    std::string rig;
    std::size_t views;
  };
  for (const Case& c : {Case{R"({"type": "quarter_sphere"})", 11}, Case{R"({"type": "view_sphere", "views": 7})", 7},
                        Case{R"({"type": "turntable", "views": 9})", 9},
                        Case{R"({"type": "trajectory", "frames": 30})", 30},
                        Case{R"({"type": "shopfloor"})", 4}, Case{R"({"type": "look_at_random"})", 1}}) {
    const ScenePreset p = ParsePreset(PresetWithRig(c.rig), "rig.json");
    const Scene s = GenerateScene(p, lib, 5);
    EXPECT_EQ(s.cameras.size(), c.views) << c.rig;
    EXPECT_TRUE(s == GenerateScene(p, lib, 5)) << c.rig;
    std::string error;
    EXPECT_TRUE(s.IsValid(&error)) << c.rig << ": " << error;
  }
  // Strict: unknown types and keys name the field.
  for (const char* bad : {R"({"type": "helicopter"})", R"({"type": "turntable", "speed": 3})",
                          R"({"type": "quarter_sphere", "views_per_row": [0]})"}) {
    try {
      ParsePreset(PresetWithRig(bad), "rig.json");
      ADD_FAILURE() << bad << " accepted";
    } catch (const SceneError& e) {
      EXPECT_NE(std::string(e.what()).find("/rig"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace testbed
