// Brown-Conrady distortion, its inverse and per-pixel ray tables (sim/lens.h).
#include "sim/lens.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/renderer.h"
#include "sim/sim_json.h"

namespace testbed {
namespace {

double RadialFactor(double r2, const Distortion& d) {
  return 1.0 + ((d.k3 * r2 + d.k2) * r2 + d.k1) * r2;
}

// f(r) = r (1 + k1 r^2 + k2 r^4 + k3 r^6) and its derivative.
double RadialF(double r, const Distortion& d) { return r * RadialFactor(r * r, d); }
double RadialDf(double r, const Distortion& d) {
  const double r2 = r * r;
  return 1.0 + 3.0 * d.k1 * r2 + 5.0 * d.k2 * r2 * r2 + 7.0 * d.k3 * r2 * r2 * r2;
}

Eigen::Vector2d Tangential(const Eigen::Vector2d& p, const Distortion& d) {
  const double x = p.x(), y = p.y(), r2 = x * x + y * y;
  return {2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
          d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y};
}

}  // namespace

bool Distortion::IsZero() const {
  return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0;
}

Distortion ParseDistortion(const JsonCursor& c) {
  const JsonObject o(c, {"k1", "k2", "p1", "p2", "k3"});
  Distortion d;
  sim_json::ReadNumber(o, "k1", &d.k1);
  sim_json::ReadNumber(o, "k2", &d.k2);
  sim_json::ReadNumber(o, "p1", &d.p1);
  sim_json::ReadNumber(o, "p2", &d.p2);
  sim_json::ReadNumber(o, "k3", &d.k3);
  return d;
}

Distortion ParseDistortion(const std::string& json_object_text, const std::string& where) {
  const Json j = sim_json::ParseJsonObjectText(json_object_text, where);
  return ParseDistortion(JsonCursor{&j, where, ""});
}

Eigen::Vector2d DistortPoint(const Eigen::Vector2d& xy, const Distortion& d) {
  const double r2 = xy.squaredNorm();
  return xy * RadialFactor(r2, d) + Tangential(xy, d);
}

Eigen::Vector2d UndistortPoint(const Eigen::Vector2d& xy_distorted, const Distortion& d,
                               int iterations) {
  // cv::undistortPoints' loop (k1, k2, p1, p2, k3 only).
  const double x0 = xy_distorted.x(), y0 = xy_distorted.y();
  double x = x0, y = y0;
  for (int i = 0; i < iterations; ++i) {
    const double r2 = x * x + y * y;
    const double icdist = 1.0 / RadialFactor(r2, d);
    if (icdist < 0) return xy_distorted;  // as OpenCV: give up
    const Eigen::Vector2d delta = Tangential({x, y}, d);
    x = (x0 - delta.x()) * icdist;
    y = (y0 - delta.y()) * icdist;
  }
  return {x, y};
}

double DistortionRadialLimit(const Distortion& d) {
  constexpr double kMaxR = 10.0, kStep = 1e-3, kMinSlope = 0.2;
  for (double r = 0; r < kMaxR; r += kStep) {
    if (RadialDf(r + kStep, d) < kMinSlope) return r;
  }
  return kMaxR;
}

Eigen::Vector2d DistortPointExtended(const Eigen::Vector2d& xy, const Distortion& d,
                                     double radial_limit) {
  const double r = xy.norm();
  if (r <= radial_limit) return DistortPoint(xy, d);
  const Eigen::Vector2d dir = xy / r;
  const double s = RadialDf(radial_limit, d);
  return dir * (RadialF(radial_limit, d) + s * (r - radial_limit)) +
         Tangential(dir * radial_limit, d);
}

Eigen::Vector2d UndistortPointExtended(const Eigen::Vector2d& p, const Distortion& d,
                                       double radial_limit) {
  if (d.IsZero()) return p;
  const auto residual = [&](const Eigen::Vector2d& x) {
    return (DistortPointExtended(x, d, radial_limit) - p).norm();
  };
  constexpr double kTol = 1e-10;
  // 1. OpenCV's fixed point inside the model's invertible region (stopped once it no
  // longer moves).
  Eigen::Vector2d x = p;
  for (int i = 0; i < 200; ++i) {
    const double icdist = 1.0 / RadialFactor(x.squaredNorm(), d);
    if (!(icdist > 0)) {
      x = p;
      break;
    }
    const Eigen::Vector2d next = (p - Tangential(x, d)) * icdist;
    const double step = (next - x).squaredNorm();
    x = next;
    if (step < 1e-26) break;
  }
  if (x.allFinite() && x.norm() <= radial_limit && residual(x) < kTol) return x;
  // 2. Newton on the extended model (monotone in r), numeric Jacobian, from the
  // inverse of the linear continuation (tangential frozen).
  {
    Eigen::Vector2d q = p;
    Eigen::Vector2d dir = q.norm() > 0 ? Eigen::Vector2d(q.normalized()) : Eigen::Vector2d(1, 0);
    for (int i = 0; i < 5; ++i) {
      q = p - Tangential(dir * radial_limit, d);
      if (q.norm() > 0) dir = q.normalized();
    }
    const double s = RadialDf(radial_limit, d);
    const double r = radial_limit + (q.norm() - RadialF(radial_limit, d)) / s;
    x = r > 0 ? Eigen::Vector2d(dir * r) : p;
  }
  if (!(x.allFinite()) || residual(x) > residual(p)) x = p;
  for (int it = 0; it < 50; ++it) {
    const Eigen::Vector2d f = DistortPointExtended(x, d, radial_limit) - p;
    if (f.norm() < kTol) break;
    const double h = 1e-7 * std::max(1.0, x.norm());
    Eigen::Matrix2d J;
    J.col(0) = (DistortPointExtended(x + Eigen::Vector2d(h, 0), d, radial_limit) -
                DistortPointExtended(x - Eigen::Vector2d(h, 0), d, radial_limit)) / (2 * h);
    J.col(1) = (DistortPointExtended(x + Eigen::Vector2d(0, h), d, radial_limit) -
                DistortPointExtended(x - Eigen::Vector2d(0, h), d, radial_limit)) / (2 * h);
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) break;
    Eigen::Vector2d step = J.inverse() * f;
    // Damped: halve until the residual decreases.
    double lambda = 1.0;
    const double f0 = f.norm();
    for (int k = 0; k < 20 && residual(x - lambda * step) >= f0; ++k) lambda *= 0.5;
    x -= lambda * step;
  }
  return x;
}

Eigen::Vector3f RayTable::CanvasDir(int u, int v) const {
  if (u >= 0 && u < width && v >= 0 && v < height) return Dir(u, v);
  const Eigen::Vector2d pd((u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy);
  if (distortion.IsZero()) {
    // Bit-identical to the pinhole path.
    return {(static_cast<float>(u) - static_cast<float>(intrinsics.cx)) /
                static_cast<float>(intrinsics.fx),
            (static_cast<float>(v) - static_cast<float>(intrinsics.cy)) /
                static_cast<float>(intrinsics.fy),
            1.0f};
  }
  const Eigen::Vector2d xu = UndistortPointExtended(pd, distortion, radial_limit);
  return {static_cast<float>(xu.x()), static_cast<float>(xu.y()), 1.0f};
}

RayTable MakeRayTable(const CameraIntrinsics& intr, const Distortion& d) {
  RayTable t;
  t.width = intr.width;
  t.height = intr.height;
  t.intrinsics = intr;
  t.distortion = d;
  t.radial_limit = DistortionRadialLimit(d);
  t.dirs.resize(static_cast<std::size_t>(intr.width) * intr.height);
  const float fx = static_cast<float>(intr.fx), fy = static_cast<float>(intr.fy);
  const float cx = static_cast<float>(intr.cx), cy = static_cast<float>(intr.cy);
  // Rows in parallel: every pixel is independent, so the table is the same for any
  // thread count.
  cv::parallel_for_(cv::Range(0, intr.height), [&](const cv::Range& rows) {
  for (int v = rows.start; v < rows.end; ++v) {
    for (int u = 0; u < intr.width; ++u) {
      Eigen::Vector3f& dir = t.dirs[static_cast<std::size_t>(v) * intr.width + u];
      if (d.IsZero()) {
        dir = {(static_cast<float>(u) - cx) / fx, (static_cast<float>(v) - cy) / fy, 1.0f};
      } else {
        const Eigen::Vector2d pd((u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy);
        const Eigen::Vector2d xu = UndistortPointExtended(pd, d, t.radial_limit);
        dir = {static_cast<float>(xu.x()), static_cast<float>(xu.y()), 1.0f};
      }
    }
  }
  });
  return t;
}

Eigen::Isometry3d InterpolatePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                  double t) {
  const Eigen::Quaterniond qa(a.rotation()), qb(b.rotation());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = qa.slerp(t, qb).normalized().toRotationMatrix();
  out.translation() = (1.0 - t) * a.translation() + t * b.translation();
  return out;
}

namespace {

std::array<int, 4> MaskBox(const cv::Mat& mask) {
  if (mask.empty() || cv::countNonZero(mask) == 0) return {-1, -1, -1, -1};
  const cv::Rect r = cv::boundingRect(mask);
  return {r.x, r.y, r.width - 1, r.height - 1};  // BOP convention: w = xmax - xmin
}

// Rows [y0, y0 + band.height) of `rays`, for the band camera `band`.
RayTable BandRays(const RayTable& rays, const CameraIntrinsics& band, int y0) {
  const int W = rays.width, rows = band.height;
  RayTable sub;
  sub.width = W;
  sub.height = rows;
  sub.intrinsics = band;
  sub.distortion = rays.distortion;
  sub.radial_limit = rays.radial_limit;
  sub.dirs.assign(rays.dirs.begin() + static_cast<std::ptrdiff_t>(y0) * W,
                  rays.dirs.begin() + static_cast<std::ptrdiff_t>(y0 + rows) * W);
  return sub;
}

// Counts, boxes and visible fraction of one instance `g` assembled from the bands: the
// in-image part from the bands' masks, the out-of-image part from the centre-row render
// `m` (there is no exposure time outside the image).
void FinishRollingShutterGt(const InstanceGt& m, InstanceGt& g) {
  const int inside_rs = cv::countNonZero(g.mask);
  const int outside_mid = m.px_count_all - cv::countNonZero(m.mask);
  g.px_count_all = inside_rs + outside_mid;
  std::array<int, 4> box = MaskBox(g.mask);
  if (outside_mid > 0 && m.bbox_obj[0] != -1) {
    if (box[0] == -1) {
      box = m.bbox_obj;
    } else {
      const int x0 = std::min(box[0], m.bbox_obj[0]), y0 = std::min(box[1], m.bbox_obj[1]);
      const int x1 = std::max(box[0] + box[2], m.bbox_obj[0] + m.bbox_obj[2]);
      const int y1 = std::max(box[1] + box[3], m.bbox_obj[1] + m.bbox_obj[3]);
      box = {x0, y0, x1 - x0, y1 - y0};
    }
  }
  g.bbox_obj = box;
  g.bbox_visib = MaskBox(g.mask_visib);
  g.visib_fract = g.px_count_all > 0 ? static_cast<double>(g.px_count_visib) / g.px_count_all : 0.0;
}

}  // namespace

Frame RenderRollingShutter(const Renderer& renderer, const CameraSpec& cam_t0,
                           const CameraSpec& cam_t1, const RollingShutterParams& params,
                           const RenderOptions& options, const RayTable* rays) {
  if (!(params.readout_fraction >= 0 && params.readout_fraction <= 1) || params.band_rows < 1) {
    throw std::invalid_argument(
        "RenderRollingShutter: need readout_fraction in [0, 1] and band_rows >= 1");
  }
  const CameraIntrinsics& in = cam_t0.intrinsics;
  const int W = in.width, H = in.height;
  const auto time_of_row = [&](double row) { return (row + 0.5) / H * params.readout_fraction; };
  CameraSpec mid_cam = cam_t0;
  mid_cam.world_from_cam =
      InterpolatePose(cam_t0.world_from_cam, cam_t1.world_from_cam, time_of_row((H - 1) / 2.0));

  Frame frame;
  frame.image.camera = cam_t0.name;
  frame.image.intrinsics = in;
  frame.image.world_from_cam = mid_cam.world_from_cam;
  cv::Mat depth(H, W, CV_32F), color, ids, normals, ocoords, ir;
  if (options.color) color.create(H, W, CV_8UC3);
  if (options.ground_truth) ids.create(H, W, CV_16U);
  if (options.normals) normals.create(H, W, CV_32FC3);
  if (options.object_coords) ocoords.create(H, W, CV_32FC3);
  if (options.ir_reflectance) ir.create(H, W, CV_32F);
  Frame mid;
  if (options.ground_truth) {
    mid = rays ? renderer.Render(mid_cam, options, *rays) : renderer.Render(mid_cam, options);
    frame.gt.instances = mid.gt.instances;
    for (InstanceGt& g : frame.gt.instances) {
      // New buffers (assigning cv::Mat::zeros would write into the shared mid masks).
      g.mask = cv::Mat(H, W, CV_8U, cv::Scalar(0));
      g.mask_visib = cv::Mat(H, W, CV_8U, cv::Scalar(0));
      g.px_count_visib = g.px_count_valid = 0;
    }
  }
  RenderOptions band_opt = options;
  band_opt.depth = true;
  for (int y0 = 0; y0 < H; y0 += params.band_rows) {
    const int rows = std::min(params.band_rows, H - y0);
    CameraSpec band = cam_t0;
    band.intrinsics.height = rows;
    band.intrinsics.cy = in.cy - y0;
    band.world_from_cam = InterpolatePose(cam_t0.world_from_cam, cam_t1.world_from_cam,
                                          time_of_row(y0 + (rows - 1) / 2.0));
    const Frame f = rays ? renderer.Render(band, band_opt, BandRays(*rays, band.intrinsics, y0))
                         : renderer.Render(band, band_opt);
    const cv::Rect dst(0, y0, W, rows);
    f.image.depth.copyTo(depth(dst));
    if (options.color) f.image.color.copyTo(color(dst));
    if (options.normals) f.gt.normals.copyTo(normals(dst));
    if (options.object_coords) f.gt.object_coords.copyTo(ocoords(dst));
    if (options.ir_reflectance) f.gt.ir_reflectance.copyTo(ir(dst));
    if (!options.ground_truth) continue;
    f.gt.instance_ids.copyTo(ids(dst));
    for (std::size_t k = 0; k < frame.gt.instances.size(); ++k) {
      InstanceGt& g = frame.gt.instances[k];
      const InstanceGt& b = f.gt.instances[k];
      b.mask.copyTo(g.mask(dst));
      b.mask_visib.copyTo(g.mask_visib(dst));
      g.px_count_visib += b.px_count_visib;
      g.px_count_valid += b.px_count_valid;
    }
  }
  if (options.depth) frame.image.depth = depth;
  frame.image.color = color;
  frame.gt.normals = normals;
  frame.gt.object_coords = ocoords;
  frame.gt.ir_reflectance = ir;
  if (!options.ground_truth) return frame;
  frame.gt.instance_ids = ids;
  for (std::size_t k = 0; k < frame.gt.instances.size(); ++k) {
    FinishRollingShutterGt(mid.gt.instances[k], frame.gt.instances[k]);
  }
  return frame;
}

}  // namespace testbed
