// Pose error functions: hand-computed cases and properties over random poses.
#include "eval/pose_error.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <opencv2/core.hpp>
#include <random>

namespace testbed {
namespace {

std::vector<Eigen::Vector3d> CubeCorners(double side) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < 8; ++i) {
    p.emplace_back((i & 1 ? 0.5 : -0.5) * side, (i & 2 ? 0.5 : -0.5) * side,
                   (i & 4 ? 0.5 : -0.5) * side);
  }
  return p;
}

ModelPoints Cube(double side = 0.1) {
  ModelInfo info;
  info.diameter = side * std::sqrt(3.0);
  return ModelPoints::FromPoints(CubeCorners(side), info, 1);
}

// Two rings of points (radius r, height h) around z: continuous symmetry about z.
ModelPoints Cylinder(double r = 0.03, double h = 0.1, int n = 72) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    p.emplace_back(r * std::cos(a), r * std::sin(a), -h / 2);
    p.emplace_back(r * std::cos(a), r * std::sin(a), h / 2);
  }
  ModelInfo info;
  info.diameter = std::sqrt(4 * r * r + h * h);
  info.symmetries_continuous.push_back(ContinuousSymmetry{});
  return ModelPoints::FromPoints(p, info, 2);
}

Eigen::Isometry3d Pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Eigen::Isometry3d RandomPose(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  const Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return Pose(q.normalized().toRotationMatrix(), Eigen::Vector3d(u(rng), u(rng), 1.0 + u(rng)));
}

Eigen::Matrix3d TestK() {
  Eigen::Matrix3d K;
  K << 525, 0, 319.5, 0, 525, 239.5, 0, 0, 1;
  return K;
}

TEST(Symmetries, CountsAndOffsetAsInTheToolkit) {
  ModelInfo none;
  EXPECT_EQ(SymmetryTransformations(none).size(), 1u);
  ModelInfo cont;
  ContinuousSymmetry c;
  c.axis = {0, 0, 1};
  c.offset = {0.1, 0.0, 0.0};
  cont.symmetries_continuous.push_back(c);
  const auto s = SymmetryTransformations(cont);
  ASSERT_EQ(s.size(), 315u);  // ceil(pi / 0.01)
  EXPECT_TRUE(s[0].isApprox(Eigen::Isometry3d::Identity()));
  for (const auto& t : s) {
    // Points on the axis (through the offset) stay put.
    EXPECT_NEAR((t * Eigen::Vector3d(0.1, 0, 0.3) - Eigen::Vector3d(0.1, 0, 0.3)).norm(), 0, 1e-12);
  }
  EXPECT_NEAR(Eigen::AngleAxisd(s[1].linear()).angle(), 2 * M_PI / 315, 1e-12);
  Eigen::Isometry3d half = Eigen::Isometry3d::Identity();
  half.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  cont.symmetries_discrete.push_back(half);
  EXPECT_EQ(SymmetryTransformations(cont).size(), 630u);
  EXPECT_EQ(SymmetryTransformations(cont, 0.1).size(), 2u * 32u);
}

TEST(PoseError, CubeWithKnownOffset) {
  const ModelPoints cube = Cube(0.1);
  const Eigen::Isometry3d gt = Pose(Eigen::Matrix3d::Identity(), {0, 0, 1});
  const Eigen::Isometry3d est = Pose(Eigen::Matrix3d::Identity(), {0.02, 0, 1});
  EXPECT_NEAR(Add(est, gt, cube), 0.02, 1e-12);
  EXPECT_NEAR(AddS(est, gt, cube), 0.02, 1e-12);
  EXPECT_NEAR(Mssd(est, gt, cube), 0.02, 1e-12);
  EXPECT_NEAR(TranslationError(est, gt), 0.02, 1e-12);
  EXPECT_NEAR(RotationError(est, gt), 0.0, 1e-7);
  // Corners at z = 0.95 move most in the image: 525 * 0.02 / 0.95 px.
  EXPECT_NEAR(Mspd(est, gt, TestK(), cube), 525 * 0.02 / 0.95, 1e-9);
  EXPECT_NEAR(cube.diameter, 0.1 * std::sqrt(3.0), 1e-12);
}

TEST(PoseError, RotationAboutZ) {
  const ModelPoints cube = Cube(0.1);
  const double a = 30 * M_PI / 180;
  const Eigen::Isometry3d gt = Pose(Eigen::Matrix3d::Identity(), {0, 0, 1});
  const Eigen::Isometry3d est =
      Pose(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(), {0, 0, 1});
  EXPECT_NEAR(RotationError(est, gt), a, 1e-12);
  EXPECT_NEAR(TranslationError(est, gt), 0, 1e-12);
  // Every corner is sqrt(2) * 0.05 from the axis and moves by a chord 2 r sin(a / 2).
  const double chord = 2 * std::sqrt(2.0) * 0.05 * std::sin(a / 2);
  EXPECT_NEAR(Add(est, gt, cube), chord, 1e-12);
  EXPECT_NEAR(Mssd(est, gt, cube), chord, 1e-12);
  // A 180 degree turn: the clamp keeps acos defined.
  const Eigen::Isometry3d flip =
      Pose(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix(), {0, 0, 1});
  EXPECT_NEAR(RotationError(flip, gt), M_PI, 1e-7);
}

TEST(PoseError, DiscreteSymmetryOfACube) {
  ModelInfo info;
  info.diameter = 0.1 * std::sqrt(3.0);
  Eigen::Isometry3d quarter = Eigen::Isometry3d::Identity();
  quarter.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  info.symmetries_discrete.push_back(quarter);
  const ModelPoints sym_cube = ModelPoints::FromPoints(CubeCorners(0.1), info, 1);
  const ModelPoints plain_cube = Cube(0.1);
  const Eigen::Isometry3d gt = Pose(Eigen::Matrix3d::Identity(), {0.05, -0.02, 0.9});
  const Eigen::Isometry3d est = gt * quarter;
  EXPECT_NEAR(Mssd(est, gt, sym_cube), 0, 1e-12);
  EXPECT_NEAR(Mspd(est, gt, TestK(), sym_cube), 0, 1e-9);
  EXPECT_GT(Mssd(est, gt, plain_cube), 0.05);
  EXPECT_NEAR(AddS(est, gt, plain_cube), 0, 1e-12);  // the corners map onto corners
  EXPECT_GT(Add(est, gt, plain_cube), 0.05);
}

TEST(PoseError, CylinderRotatedAboutItsAxis) {
  const ModelPoints cyl = Cylinder();
  const Eigen::Isometry3d gt = Pose(
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(), {0.1, 0, 1});
  const Eigen::Isometry3d est =
      gt * Pose(Eigen::AngleAxisd(37 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                Eigen::Vector3d::Zero());
  // Discretisation: 315 steps, at most half a step of arc at radius 0.03.
  const double half_step = 0.03 * 2 * std::sin(M_PI / 315 / 2);
  EXPECT_LE(Mssd(est, gt, cyl), half_step + 1e-12);
  EXPECT_LE(Mspd(est, gt, TestK(), cyl), 525 * half_step / 0.9);
  EXPECT_GT(Add(est, gt, cyl), 0.01);
  EXPECT_LT(AddS(est, gt, cyl), 0.003);  // ring spacing 2 pi 0.03 / 72 = 2.6 mm
  EXPECT_NEAR(RotationError(est, gt), 37 * M_PI / 180, 1e-9);
}

TEST(PoseError, PropertiesOverRandomPoses) {
  std::mt19937_64 rng(7);
  const ModelPoints cube = Cube(0.08);
  const ModelPoints cyl = Cylinder();
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Isometry3d gt = RandomPose(rng);
    for (const ModelPoints* m : {&cube, &cyl}) {
      EXPECT_NEAR(Add(gt, gt, *m), 0, 1e-12);
      EXPECT_NEAR(AddS(gt, gt, *m), 0, 1e-12);
      EXPECT_NEAR(Mssd(gt, gt, *m), 0, 1e-12);
      EXPECT_NEAR(Mspd(gt, gt, TestK(), *m), 0, 1e-9);
      EXPECT_NEAR(RotationError(gt, gt), 0, 1e-6);
      // Any pose of the symmetry set scores as the GT under MSSD / MSPD.
      const Eigen::Isometry3d& s = m->symmetries[rng() % m->symmetries.size()];
      EXPECT_NEAR(Mssd(gt * s, gt, *m), 0, 1e-9);
      EXPECT_NEAR(Mspd(gt * s, gt, TestK(), *m), 0, 1e-6);
      // MSSD <= max distance without symmetries; ADD-S <= ADD.
      const Eigen::Isometry3d est = RandomPose(rng);
      EXPECT_LE(AddS(est, gt, *m), Add(est, gt, *m) + 1e-12);
      double max_d = 0;
      for (const auto& p : m->points) max_d = std::max(max_d, (est * p - gt * p).norm());
      EXPECT_LE(Mssd(est, gt, *m), max_d + 1e-12);
      // Brute-force MSSD equals the bounded search.
      double brute = std::numeric_limits<double>::infinity();
      for (const auto& sym : m->symmetries) {
        double mx = 0;
        for (const auto& p : m->points) mx = std::max(mx, (est * p - gt * (sym * p)).norm());
        brute = std::min(brute, mx);
      }
      EXPECT_NEAR(Mssd(est, gt, *m), brute, 1e-12);
    }
  }
}

TEST(PoseError, AddSIsFastAndExactOn10kPoints) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 10000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
  ModelInfo info;
  info.diameter = 0.17;
  const ModelPoints m = ModelPoints::FromPoints(pts, info, 3);
  const Eigen::Isometry3d gt = RandomPose(rng);
  const Eigen::Isometry3d est = gt * Pose(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                                          Eigen::Vector3d(0.003, 0, 0));
  const auto t0 = std::chrono::steady_clock::now();
  const double adds = AddS(est, gt, m);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(secs, 0.5);
  // Brute force on every 50th point.
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < m.points.size(); i += 50, ++n) {
    double best = 1e9;
    for (const auto& q : m.points) best = std::min(best, (gt * m.points[i] - est * q).norm());
    sum += best;
    EXPECT_NEAR(std::sqrt(m.NearestSquaredDistance(est.inverse() * (gt * m.points[i]))), best, 1e-12);
  }
  EXPECT_NEAR(adds, sum / n, 0.1 * sum / n + 1e-4);  // same order (subset mean)
  EXPECT_GT(adds, 0);
}

// A fronto-parallel square plate (half size a at z = 0 of the object), ray cast by hand.
cv::Mat RenderPlate(const DepthRenderRequest& r, double a) {
  cv::Mat d(r.roi.height, r.roi.width, CV_32F, cv::Scalar(0));
  const Eigen::Vector3d t = r.cam_from_obj.translation();
  for (int y = 0; y < r.roi.height; ++y) {
    for (int x = 0; x < r.roi.width; ++x) {
      const double rx = (x + r.roi.x - r.K(0, 2)) / r.K(0, 0);
      const double ry = (y + r.roi.y - r.K(1, 2)) / r.K(1, 1);
      const double X = rx * t.z() - t.x(), Y = ry * t.z() - t.y();
      if (std::abs(X) <= a && std::abs(Y) <= a) d.at<float>(y, x) = static_cast<float>(t.z());
    }
  }
  return d;
}

TEST(Vsd, PlateShiftedInDepthThroughACallback) {
  const double a = 0.02;
  std::vector<Eigen::Vector3d> pts = {{-a, -a, 0}, {a, -a, 0}, {-a, a, 0}, {a, a, 0}};
  ModelInfo info;
  info.diameter = 2 * std::sqrt(2.0) * a;
  const ModelPoints plate = ModelPoints::FromPoints(pts, info, 9);
  const DepthRenderFn fn = [a](const DepthRenderRequest& r) { return RenderPlate(r, a); };
  const cv::Mat no_depth = cv::Mat::zeros(480, 640, CV_32F);  // missing: visible everywhere
  const Eigen::Isometry3d gt = Pose(Eigen::Matrix3d::Identity(), {0, 0, 1});
  VsdOptions opt;
  std::vector<double> e = Vsd(gt, gt, plate, no_depth, TestK(), fn, opt);
  ASSERT_EQ(e.size(), 10u);
  for (double v : e) EXPECT_EQ(v, 0.0);
  // Same silhouette (same x, y / z ratio not needed: the plate is centred), 0.27 d deeper.
  const double dz = 0.27 * plate.diameter;
  const Eigen::Isometry3d est = Pose(Eigen::Matrix3d::Identity(), {0, 0, 1 + dz});
  e = Vsd(est, gt, plate, no_depth, TestK(), fn, opt);
  // The farther plate is smaller: pixels of the GT only are in exactly one mask.
  const cv::Rect full(0, 0, 640, 480);
  DepthRenderRequest rq;
  rq.K = TestK();
  rq.roi = full;
  rq.cam_from_obj = gt;
  const int n_gt = cv::countNonZero(RenderPlate(rq, a));
  rq.cam_from_obj = est;
  const int n_est = cv::countNonZero(RenderPlate(rq, a));
  const double comp = static_cast<double>(n_gt - n_est) / n_gt;
  for (int i = 0; i < 10; ++i) {
    // Distances along rays differ by dz * f >= dz: costly for tau <= 0.25, free above
    // (f - 1 < 1e-3 near the principal point).
    const double expected = opt.taus[i] < 0.27 ? 1.0 : comp;
    EXPECT_NEAR(e[i], expected, 1e-12) << "tau " << opt.taus[i];
  }
  // Far apart: empty intersection, error 1.
  e = Vsd(Pose(Eigen::Matrix3d::Identity(), {0.3, 0, 1}), gt, plate, no_depth, TestK(), fn, opt);
  for (double v : e) EXPECT_EQ(v, 1.0);
  // An occluder 10 cm in front of the plate hides the GT: both masks empty -> 1.
  cv::Mat occluded(480, 640, CV_32F, cv::Scalar(0.9f));
  e = Vsd(gt, gt, plate, occluded, TestK(), fn, opt);
  for (double v : e) EXPECT_EQ(v, 1.0);
}

TEST(Vsd, RayCasterAtGroundTruthAndShifted) {
  const ModelLibrary lib = ModelLibrary::Builtin();
  const int id = lib.Ids().front();
  const auto model = lib.Get(id);
  const ModelPoints mp = ModelPoints::FromMesh(model->mesh, model->info, id);
  ObjectDepthRenderer renderer(lib);
  const Eigen::Isometry3d gt = Pose(
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix(), {0.02, 0.01, 0.8});
  // Test depth = the object alone at the GT, as the whole image.
  DepthRenderRequest rq;
  rq.obj_id = id;
  rq.cam_from_obj = gt;
  rq.K = TestK();
  rq.width = 640;
  rq.height = 480;
  rq.roi = cv::Rect(0, 0, 640, 480);
  const cv::Mat depth = renderer.Render(rq);
  ASSERT_GT(cv::countNonZero(depth), 100);
  // The silhouette bounds hold every rendered pixel.
  const cv::Rect b = SilhouetteBounds(gt, mp, TestK(), 640, 480);
  EXPECT_EQ(cv::countNonZero(depth(b)), cv::countNonZero(depth));
  std::vector<double> e = Vsd(gt, gt, mp, depth, TestK(), renderer.Fn());
  for (double v : e) EXPECT_EQ(v, 0.0);
  const Eigen::Isometry3d far = Pose(gt.linear(), gt.translation() + Eigen::Vector3d(0, 0, 0.3 * mp.diameter));
  e = Vsd(far, gt, mp, depth, TestK(), renderer.Fn());
  EXPECT_GT(e[0], 0.9);
  EXPECT_GT(e[4], 0.5);  // tau 0.25 < 0.3
  EXPECT_LT(e[9], 0.6);  // tau 0.5: only silhouette changes cost
  EXPECT_GT(renderer.SecondsRendering(), 0.0);
}

}  // namespace
}  // namespace testbed
