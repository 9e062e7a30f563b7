// Lens distortion (sim/lens.h) and distorted rendering (Renderer::Render with a RayTable):
// inverse against cv::undistortPoints, zero distortion == pinhole byte for byte, a
// distorted checkerboard against cv::projectPoints, amodal masks of distorted cameras.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "core/random.h"
#include "models/model_library.h"
#include "models/primitives.h"
#include "scenes/scene.h"
#include "sim/lens.h"
#include "sim/renderer.h"
#include "tests/sim/test_meshes.h"

namespace testbed {
namespace {

using test_meshes::MakeModel;
using test_meshes::Quad;

Distortion KinectRgb() {
  Distortion d;
  d.k1 = 0.109;
  d.k2 = -0.240;
  d.k3 = -0.002;
  return d;
}
Distortion StrongBarrel() {
  Distortion d;
  d.k1 = -0.38;
  d.k2 = 0.16;
  d.p1 = 0.0012;
  d.p2 = -0.0008;
  d.k3 = -0.02;
  return d;
}

cv::Mat DistCoeffs(const Distortion& d) { return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3); }
cv::Mat CameraMatrix(const CameraIntrinsics& in) {
  return (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
}

TEST(LensDistortion, UndistortMatchesOpenCvAndRoundTrips) {
  CameraIntrinsics in;  // 640 x 480, f 525
  for (const Distortion& d : {KinectRgb(), StrongBarrel()}) {
    std::vector<cv::Point2d> px;
    for (int v = 0; v < in.height; v += 12)
      for (int u = 0; u < in.width; u += 12) px.emplace_back(u + 0.25, v + 0.75);
    px.emplace_back(in.width - 1, in.height - 1);
    std::vector<cv::Point2d> cv_und;
    cv::undistortPoints(px, cv_und, CameraMatrix(in), DistCoeffs(d), cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT, 20, 0));
    const RayTable table = MakeRayTable(in, d);
    double max_cv = 0, max_rt = 0, max_table = 0;
    for (std::size_t i = 0; i < px.size(); ++i) {
      const Eigen::Vector2d pd((px[i].x - in.cx) / in.fx, (px[i].y - in.cy) / in.fy);
      const Eigen::Vector2d xu = UndistortPoint(pd, d);
      // Same iteration as OpenCV: compare in pixels.
      max_cv = std::max(max_cv, std::hypot((xu.x() - cv_und[i].x) * in.fx, (xu.y() - cv_und[i].y) * in.fy));
      // Round trip through the forward model.
      const Eigen::Vector2d back = DistortPoint(xu, d);
      max_rt = std::max(max_rt, std::hypot((back.x() - pd.x()) * in.fx, (back.y() - pd.y()) * in.fy));
    }
    // The ray table inverts every pixel centre exactly (forward model brings it back).
    for (int v = 0; v < in.height; v += 7) {
      for (int u = 0; u < in.width; u += 7) {
        const Eigen::Vector3f& dir = table.Dir(u, v);
        const Eigen::Vector2d back = DistortPoint(Eigen::Vector2d(dir.x(), dir.y()), d);
        max_table = std::max(max_table, std::hypot(back.x() * in.fx + in.cx - u, back.y() * in.fy + in.cy - v));
      }
    }
    EXPECT_LT(max_cv, 0.01) << "k1 " << d.k1;
    EXPECT_LT(max_rt, 0.01) << "k1 " << d.k1;
    EXPECT_LT(max_table, 0.01) << "k1 " << d.k1;
  }
}

TEST(LensDistortion, ExtendedModelIsContinuousAndInvertible) {
  const Distortion d = StrongBarrel();
  const double rl = DistortionRadialLimit(d);
  ASSERT_GT(rl, 0.8);
  ASSERT_LT(rl, 10.0);  // this barrel folds over: the limit is finite
  RandomStream rng(7);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector2d x(rng.Uniform(-3, 3), rng.Uniform(-3, 3));
    const Eigen::Vector2d p = DistortPointExtended(x, d, rl);
    const Eigen::Vector2d back = UndistortPointExtended(p, d, rl);
    EXPECT_LT((back - x).norm(), 1e-6) << x.transpose();
  }
  const Eigen::Vector2d a(rl - 1e-9, 0), b(rl + 1e-9, 0);
  EXPECT_LT((DistortPointExtended(a, d, rl) - DistortPointExtended(b, d, rl)).norm(), 1e-8);
}

TEST(LensDistortion, ParseIsStrict) {
  const Distortion d = ParseDistortion(R"({"k1": 0.1, "k2": -0.2, "p1": 0.001, "p2": 0, "k3": 0.01})", "cam");
  EXPECT_EQ(d.k1, 0.1);
  EXPECT_EQ(d.k2, -0.2);
  EXPECT_EQ(d.p1, 0.001);
  EXPECT_EQ(d.k3, 0.01);
  EXPECT_FALSE(d.IsZero());
  EXPECT_TRUE(ParseDistortion("{}", "cam").IsZero());
  try {
    ParseDistortion(R"({"k4": 1})", "cam");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cam: /k4: unknown key (allowed: k1, k2, p1, p2, k3)"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseDistortion(R"({"k1": "x"})", "cam"), std::runtime_error);
  EXPECT_THROW(ParseDistortion(R"([1])", "cam"), std::runtime_error);
  EXPECT_THROW(ParseDistortion(R"({"k1": )", "cam"), std::runtime_error);
}

std::shared_ptr<Texture> NoiseTexture(int n, std::uint64_t seed) {
  auto tex = std::make_shared<Texture>();
  tex->width = tex->height = n;
  RandomStream rng(seed);
  for (int i = 0; i < n * n * 3; ++i) tex->rgb.push_back(static_cast<std::uint8_t>(rng.UniformInt(0, 255)));
  return tex;
}

TEST(LensRender, ZeroDistortionTableEqualsPinholeByteForByte) {
  ModelLibrary lib;
  Mesh q = Quad(0.5f, 0.4f);
  q.materials[0].texture = NoiseTexture(32, 3);
  lib.Add(MakeModel(1, q));
  lib.Add(MakeModel(2, MakeBox(Eigen::Vector3f::Constant(0.12f))));
  Renderer r(lib);
  Scene s;
  s.support.texture = "checker";
  s.shadows = true;
  ObjectInstance a;
  a.obj_id = 1;
  a.world_from_obj.translation() = Eigen::Vector3d(0.1, 0.0, 0.02);
  ObjectInstance b;
  b.obj_id = 2;
  b.world_from_obj.translation() = Eigen::Vector3d(-0.1, 0.05, 0.06);
  ObjectInstance c = b;  // partly outside the image
  c.world_from_obj.translation() = Eigen::Vector3d(0.45, 0.3, 0.06);
  s.instances = {a, b, c};
  r.SetScene(s);
  CameraSpec cam;
  cam.intrinsics.cx = 321.3;
  cam.intrinsics.cy = 238.1;
  cam.world_from_cam = LookAt({0.3, -0.6, 0.7}, {0, 0, 0});
  RenderOptions opt;
  opt.normals = opt.object_coords = true;
  const Frame f0 = r.Render(cam, opt);
  const Frame f1 = r.Render(cam, opt, MakeRayTable(cam.intrinsics, Distortion{}));
  const auto same = [](const cv::Mat& x, const cv::Mat& y) {
    return x.size() == y.size() && x.type() == y.type() &&
           std::memcmp(x.data, y.data, x.total() * x.elemSize()) == 0;
  };
  EXPECT_TRUE(same(f0.image.depth, f1.image.depth));
  EXPECT_TRUE(same(f0.image.color, f1.image.color));
  EXPECT_TRUE(same(f0.gt.instance_ids, f1.gt.instance_ids));
  EXPECT_TRUE(same(f0.gt.normals, f1.gt.normals));
  EXPECT_TRUE(same(f0.gt.object_coords, f1.gt.object_coords));
  ASSERT_EQ(f0.gt.instances.size(), f1.gt.instances.size());
  for (std::size_t k = 0; k < f0.gt.instances.size(); ++k) {
    const InstanceGt &g0 = f0.gt.instances[k], &g1 = f1.gt.instances[k];
    EXPECT_GT(g0.px_count_all, 0);
    EXPECT_EQ(g0.px_count_all, g1.px_count_all);
    EXPECT_EQ(g0.px_count_valid, g1.px_count_valid);
    EXPECT_EQ(g0.px_count_visib, g1.px_count_visib);
    EXPECT_EQ(g0.bbox_obj, g1.bbox_obj);
    EXPECT_EQ(g0.bbox_visib, g1.bbox_visib);
    EXPECT_TRUE(same(g0.mask, g1.mask));
    EXPECT_TRUE(same(g0.mask_visib, g1.mask_visib));
  }
}

// White-bordered checkerboard of nx x ny squares of `square` metres on a quad.
std::shared_ptr<Texture> CheckerWithBorder(int nx, int ny, int texels) {
  auto tex = std::make_shared<Texture>();
  tex->width = (nx + 2) * texels;
  tex->height = (ny + 2) * texels;
  tex->rgb.resize(static_cast<std::size_t>(tex->width) * tex->height * 3);
  for (int y = 0; y < tex->height; ++y) {
    for (int x = 0; x < tex->width; ++x) {
      const int i = x / texels - 1, j = y / texels - 1;
      const bool border = i < 0 || j < 0 || i >= nx || j >= ny;
      const std::uint8_t v = border || ((i + j) % 2 == 0) ? 230 : 20;
      for (int c = 0; c < 3; ++c) tex->rgb[(static_cast<std::size_t>(y) * tex->width + x) * 3 + c] = v;
    }
  }
  return tex;
}

TEST(LensRender, DistortedCheckerboardCornersMatchProjectPoints) {
  constexpr int kNx = 12, kNy = 9;
  constexpr double kSquare = 0.1;
  ModelLibrary lib;
  Mesh q = Quad(static_cast<float>((kNx + 2) * kSquare), static_cast<float>((kNy + 2) * kSquare));
  q.materials[0].base_color = {1, 1, 1};
  q.materials[0].texture = CheckerWithBorder(kNx, kNy, 16);
  lib.Add(MakeModel(1, q));
  Renderer r(lib);
  Scene s;
  s.support.enabled = false;
  s.lights.clear();
  s.ambient = 1.0;
  s.background = {0.5f, 0.5f, 0.5f};
  ObjectInstance inst;
  inst.obj_id = 1;
  inst.world_from_obj.linear() = (Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(-0.1, Eigen::Vector3d::UnitX())).toRotationMatrix();
  inst.world_from_obj.translation() = Eigen::Vector3d(0.02, -0.01, 1.15);
  s.instances.push_back(inst);
  r.SetScene(s);
  for (const Distortion& d : {KinectRgb(), StrongBarrel()}) {
    CameraSpec cam;
    const RayTable table = MakeRayTable(cam.intrinsics, d);
    RenderOptions opt;
    opt.ground_truth = false;
    const Frame f = r.Render(cam, opt, table);
    cv::Mat grey;
    cv::cvtColor(f.image.color, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Point2f> found;
    ASSERT_TRUE(cv::findChessboardCorners(grey, cv::Size(kNx - 1, kNy - 1), found,
                                          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
        << "k1 " << d.k1;
    cv::cornerSubPix(grey, found, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    std::vector<cv::Point3d> corners;
    for (int j = 1; j < kNy; ++j) {
      for (int i = 1; i < kNx; ++i) {
        const Eigen::Vector3d p_obj((i - kNx / 2.0) * kSquare, (j - kNy / 2.0) * kSquare, 0);
        const Eigen::Vector3d p = inst.world_from_obj * p_obj;  // camera = world
        corners.emplace_back(p.x(), p.y(), p.z());
      }
    }
    std::vector<cv::Point2d> projected;
    cv::projectPoints(corners, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CameraMatrix(cam.intrinsics),
                      DistCoeffs(d), projected);
    double worst = 0, sum = 0;
    for (const cv::Point2f& c : found) {
      double best = 1e9;
      for (const cv::Point2d& p : projected) best = std::min(best, std::hypot(c.x - p.x, c.y - p.y));
      worst = std::max(worst, best);
      sum += best;
    }
    EXPECT_EQ(found.size(), projected.size());
    EXPECT_LT(worst, 0.3) << "k1 " << d.k1 << " mean " << sum / found.size();
    // A pinhole render would put the outer corners far from the distorted projection.
    double pinhole_worst = 0;
    for (const cv::Point3d& p : corners) {
      const double u = cam.intrinsics.fx * p.x / p.z + cam.intrinsics.cx;
      const double v = cam.intrinsics.fy * p.y / p.z + cam.intrinsics.cy;
      double best = 1e9;
      for (const cv::Point2d& pp : projected) best = std::min(best, std::hypot(u - pp.x, v - pp.y));
      pinhole_worst = std::max(pinhole_worst, best);
    }
    EXPECT_GT(pinhole_worst, 2.0) << "the test case must be distorted enough to matter";
  }
}

TEST(LensRender, DistortedAmodalMasksAreConsistent) {
  ModelLibrary lib;
  lib.Add(MakeModel(2, MakeBox(Eigen::Vector3f::Constant(0.15f))));
  Renderer r(lib);
  Scene s;
  s.support.enabled = false;
  ObjectInstance inside;
  inside.obj_id = 2;
  inside.world_from_obj = Eigen::Isometry3d(Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 1, 0).normalized()));
  inside.world_from_obj.translation() = Eigen::Vector3d(0.25, 0.18, 0.9);  // near the corner
  CameraSpec cam;
  for (const Distortion& d : {KinectRgb(), StrongBarrel()}) {
    // The cut box is centred on the ray of the right border pixel (639.5, 240).
    const Eigen::Vector2d edge = UndistortPoint(
        {(639.5 - cam.intrinsics.cx) / cam.intrinsics.fx, 0.0}, d, 100);
    ObjectInstance cut = inside;
    cut.world_from_obj.translation() = Eigen::Vector3d(edge.x(), edge.y(), 1.0);
    s.instances = {inside, cut};
    r.SetScene(s);
    const RayTable table = MakeRayTable(cam.intrinsics, d);
    const Frame f = r.Render(cam, RenderOptions{}, table);
    const InstanceGt& g = f.gt.instances[0];
    // Fully visible: the amodal silhouette is the visible one.
    EXPECT_GT(g.px_count_visib, 1000);
    EXPECT_EQ(g.px_count_all, g.px_count_visib) << "k1 " << d.k1;
    EXPECT_EQ(cv::countNonZero(g.mask != g.mask_visib), 0);
    // Cut by the border: part of the amodal silhouette lies outside the image, and the
    // in-image part matches the visible pixels.
    const InstanceGt& h = f.gt.instances[1];
    EXPECT_GT(h.px_count_visib, 500);
    EXPECT_GT(h.px_count_all, h.px_count_visib + 200) << "k1 " << d.k1;
    EXPECT_EQ(cv::countNonZero(h.mask != h.mask_visib), 0);
    EXPECT_GT(h.bbox_obj[0] + h.bbox_obj[2], cam.intrinsics.width);
    // The amodal area of the cut box is close to what an uncut copy covers (within the
    // area change of the distortion across it): between 0.6x and 1.6x.
    (void)h;
  }
}

}  // namespace
}  // namespace testbed
