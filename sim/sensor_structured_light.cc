// Structured light (Kinect v1 / PrimeSense), SENSORS.md section 1.
//
// Per pixel, in order (every draw keyed by its own stream, see SensorStream):
//   1. exact depth, normals, clean colour from the render; projector shadow by casting
//      the segment surface point -> projector centre (camera origin + b x) and checking
//      the projector frustum (the projector has the depth camera's intrinsics [design]);
//   2. SimKinect shift: (dx, dy) ~ N(0, sigma_L^2) with Nguyen's lateral sigma_L(theta)
//      (SimKinect uses a fixed 0.5 px); bilinear resampling of the exact depth where all
//      four neighbours are valid, nearest neighbour otherwise (so no blending with 0);
//   3. Nguyen axial noise on z, grazing dropout (70 -> 85 deg linear), dark-surface
//      dropout (albedo proxy = linear luminance of the clean render, i.e. albedo times
//      the scene's shading [design]; threshold dark_albedo_min + slope (z - ref));
//   4. disparity d = f b / z, quantised to 1/8 px;
//   5. the SimKinect window filter over a fixed dot pattern, as a gather: a dot centre is
//      accepted when more than n / 1.2 of its window's dots are valid and then more than
//      n / 1.2 are inliers (|d - mean| w < 0.1, w = 1 / (1.44 r^2), w = 1 at r = 0);
//      every pixel takes the nearest accepted centre within r^2 <= 9 (ties: first centre
//      in raster order), exactly what SimKinect's scatter with its fill weights gives;
//   6. disparity noise N(0, (1/48 px)^2) on the centre's unquantised disparity, then
//      re-quantisation to 1/8 px [departure: SimKinect adds it to the cm-rounded depth's
//      disparity with a +0.5 offset; on our unrounded depth that offset would only bias
//      the result by half a step]. Depth z = f b / d lies on the 1/8-px lattice.
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>

#include "sim/sensor_internal.h"

namespace testbed {
namespace sensor_internal {
namespace {

constexpr std::uint8_t kValidCode = 0;

const cv::Mat& CachedDots(const StructuredLightParams& p, int w, int h) {
  static std::mutex mu;
  static std::map<std::tuple<std::uint64_t, double, int, int>, cv::Mat> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto& m = cache[{p.dot_seed, p.dot_density, w, h}];
  if (m.empty()) m = DotPattern(p, w, h);
  return m;
}

struct Offset {
  int dx, dy, r2;
};

}  // namespace

void ApplyStructuredLight(const CaptureContext& ctx, SensorFrame& out) {
  const SensorPreset& preset = *ctx.preset;
  const StructuredLightParams& sl = preset.structured_light;
  const SensorEffects& fx = preset.effects;
  const CameraSpec& cam = ctx.cam;
  const int W = cam.intrinsics.width, H = cam.intrinsics.height;
  const double f = sl.focal_px > 0 ? sl.focal_px : cam.intrinsics.fx;
  const double fb = f * sl.baseline_m;
  const int threads = ctx.options.threads;
  const cv::Mat& z0 = out.depth_exact;
  cv::Mat& reason = out.invalid_reason;
  const cv::Mat& normals = out.frame.gt.normals;
  const cv::Mat& color = out.frame.image.color;

  // 1. Projector shadow.
  if (fx.projector_shadow) {
    const cv::Mat pts = PointsFromDepth(cam, z0, ctx.dirs);
    const cv::Mat occ =
        ctx.renderer->Occluded(cam, pts, Eigen::Vector3d(sl.baseline_m, 0, 0), threads);
    const CameraIntrinsics& in = cam.intrinsics;
    ForRows(threads, H, [&](int y) {
      const auto* p = pts.ptr<cv::Vec3f>(y);
      const auto* o = occ.ptr<std::uint8_t>(y);
      auto* r = reason.ptr<std::uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        if (r[x] != kValidCode) continue;
        const double X = p[x][0] - sl.baseline_m, Y = p[x][1], Z = p[x][2];
        const double up = in.fx * X / Z + in.cx, vp = in.fy * Y / Z + in.cy;
        const double m = sl.projector_margin_px;
        const bool outside =
            !(up >= -0.5 - m && up < W - 0.5 + m && vp >= -0.5 - m && vp < H - 0.5 + m);
        if (o[x] || outside) r[x] = static_cast<std::uint8_t>(DepthInvalid::kProjectorShadow);
      }
    });
  }

  // Angle between the surface normal and the viewing ray, per pixel.
  cv::Mat theta(H, W, CV_32F, cv::Scalar(0));
  ForRows(threads, H, [&](int y) {
    const auto* n = normals.ptr<cv::Vec3f>(y);
    auto* t = theta.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const Eigen::Vector3f d = ctx.dirs.Dir(cam, x, y).normalized();
      const float c = std::fabs(n[x][0] * d.x() + n[x][1] * d.y() + n[x][2] * d.z());
      t[x] = std::acos(std::min(1.0f, c));
    }
  });

  // 2-4. Shift, axial noise, dropouts, disparity.
  cv::Mat state(H, W, CV_8U);
  cv::Mat dc(H, W, CV_32F, cv::Scalar(0)), dq(H, W, CV_32F, cv::Scalar(0));
  const std::uint64_t k_shift = ctx.Prefix(SensorStream::kLateralShift);
  const std::uint64_t k_axial = ctx.Prefix(SensorStream::kAxialNoise);
  const std::uint64_t k_graze = ctx.Prefix(SensorStream::kGrazingDropout);
  const double step = sl.disparity_step_px;
  const double g0 = sl.grazing_start_deg * M_PI / 180, g1 = sl.grazing_end_deg * M_PI / 180;
  ForRows(threads, H, [&](int y) {
    auto* st = state.ptr<std::uint8_t>(y);
    auto* dcr = dc.ptr<float>(y);
    auto* dqr = dq.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
      int sx = x, sy = y;
      double z;
      if (fx.lateral_noise) {
        const double th = reason.at<std::uint8_t>(y, x) == kValidCode ? theta.at<float>(y, x) : 0.0;
        const double s = LateralSigmaNguyen(sl, th);
        const double fxs = x + s * NormalFromKey(CaptureContext::Key(k_shift, pix, 0));
        const double fys = y + s * NormalFromKey(CaptureContext::Key(k_shift, pix, 1));
        const double cxs = std::min<double>(W - 1, std::max(0.0, fxs));
        const double cys = std::min<double>(H - 1, std::max(0.0, fys));
        sx = static_cast<int>(std::lround(cxs));
        sy = static_cast<int>(std::lround(cys));
        const std::uint8_t rs = reason.at<std::uint8_t>(sy, sx);
        if (rs != kValidCode) {
          st[x] = rs;
          continue;
        }
        const int x0 = static_cast<int>(std::floor(cxs)), y0 = static_cast<int>(std::floor(cys));
        const int x1 = std::min(W - 1, x0 + 1), y1 = std::min(H - 1, y0 + 1);
        const double ax = cxs - x0, ay = cys - y0;
        const bool all = reason.at<std::uint8_t>(y0, x0) == kValidCode &&
                         reason.at<std::uint8_t>(y0, x1) == kValidCode &&
                         reason.at<std::uint8_t>(y1, x0) == kValidCode &&
                         reason.at<std::uint8_t>(y1, x1) == kValidCode;
        if (all) {
          z = (1 - ay) * ((1 - ax) * z0.at<float>(y0, x0) + ax * z0.at<float>(y0, x1)) +
              ay * ((1 - ax) * z0.at<float>(y1, x0) + ax * z0.at<float>(y1, x1));
        } else {
          z = z0.at<float>(sy, sx);
        }
      } else {
        const std::uint8_t rs = reason.at<std::uint8_t>(y, x);
        if (rs != kValidCode) {
          st[x] = rs;
          continue;
        }
        z = z0.at<float>(y, x);
      }
      const double th = theta.at<float>(sy, sx);
      if (fx.axial_noise) {
        z += AxialSigmaNguyen(sl, z, th) * NormalFromKey(CaptureContext::Key(k_axial, pix));
      }
      if (fx.grazing_dropout && th > g0) {
        const double prob = std::min(1.0, (th - g0) / (g1 - g0));
        if (UniformFromKey(CaptureContext::Key(k_graze, pix)) < prob) {
          st[x] = static_cast<std::uint8_t>(DepthInvalid::kGrazingAngle);
          continue;
        }
      }
      if (fx.dark_dropout) {
        const float albedo = LinearLuminance(color.ptr<std::uint8_t>(sy) + 3 * sx);
        if (albedo < sl.dark_albedo_min + sl.dark_albedo_slope * (z - sl.dark_ref_m)) {
          st[x] = static_cast<std::uint8_t>(DepthInvalid::kDarkOrSpecular);
          continue;
        }
      }
      if (!(z > 0)) {
        st[x] = static_cast<std::uint8_t>(DepthInvalid::kOutOfRange);
        continue;
      }
      const double d = fb / z;
      st[x] = kValidCode;
      dcr[x] = static_cast<float>(d);
      dqr[x] = static_cast<float>(fx.quantization ? std::round(d / step) * step : d);
    }
  });

  // 5. Window filter (gather).
  cv::Mat src_x(H, W, CV_16S), src_y(H, W, CV_16S);  // chosen source centre, -1 = none
  if (fx.window_filter) {
    const cv::Mat& dots = CachedDots(sl, W, H);
    const int half = sl.window_size / 2;
    std::vector<float> wgt((2 * half + 1) * (2 * half + 1));
    for (int j = -half; j <= half; ++j) {
      for (int i = -half; i <= half; ++i) {
        const double r2 = i * i + j * j;
        wgt[(j + half) * (2 * half + 1) + (i + half)] =
            static_cast<float>(r2 == 0 ? 1.0 : 1.0 / (1.44 * r2));
      }
    }
    cv::Mat accepted(H, W, CV_8U, cv::Scalar(0));
    const double ratio = sl.window_valid_ratio, inl = sl.window_inlier_px;
    ForRows(threads, H, [&](int y) {
      const auto* drow = dots.ptr<std::uint8_t>(y);
      const auto* strow = state.ptr<std::uint8_t>(y);
      auto* acc = accepted.ptr<std::uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        if (!drow[x] || strow[x] != kValidCode) continue;
        int n_dots = 0, n_valid = 0, n_pix = 0;
        double sum = 0;
        const int ya = std::max(0, y - half), yb = std::min(H - 1, y + half);
        const int xa = std::max(0, x - half), xb = std::min(W - 1, x + half);
        for (int yy = ya; yy <= yb; ++yy) {
          const auto* dr = dots.ptr<std::uint8_t>(yy);
          const auto* sr = state.ptr<std::uint8_t>(yy);
          const float* qr = dq.ptr<float>(yy);
          for (int xx = xa; xx <= xb; ++xx) {
            const bool v = sr[xx] == kValidCode;
            n_dots += dr[xx];
            if (v) {
              n_valid += dr[xx];
              sum += qr[xx];
              ++n_pix;
            }
          }
        }
        if (!(n_valid > n_dots / ratio)) continue;
        const double mean = sum / n_pix;
        int n_in = 0;
        for (int yy = ya; yy <= yb; ++yy) {
          const auto* dr = dots.ptr<std::uint8_t>(yy);
          const auto* sr = state.ptr<std::uint8_t>(yy);
          const float* qr = dq.ptr<float>(yy);
          const float* wr = &wgt[(yy - y + half) * (2 * half + 1) + half];
          for (int xx = xa; xx <= xb; ++xx) {
            if (!dr[xx] || sr[xx] != kValidCode) continue;
            if (std::fabs(qr[xx] - mean) * wr[xx - x] < inl) ++n_in;
          }
        }
        if (n_in > n_dots / ratio) acc[x] = 1;
      }
    });
    std::vector<Offset> offs;
    const int rr = static_cast<int>(std::floor(std::sqrt(sl.window_fill_radius2)));
    for (int j = -rr; j <= rr; ++j) {
      for (int i = -rr; i <= rr; ++i) {
        if (i * i + j * j <= sl.window_fill_radius2) offs.push_back({i, j, i * i + j * j});
      }
    }
    std::stable_sort(offs.begin(), offs.end(), [](const Offset& a, const Offset& b) {
      if (a.r2 != b.r2) return a.r2 < b.r2;
      if (a.dy != b.dy) return a.dy < b.dy;
      return a.dx < b.dx;
    });
    ForRows(threads, H, [&](int y) {
      auto* sxr = src_x.ptr<std::int16_t>(y);
      auto* syr = src_y.ptr<std::int16_t>(y);
      for (int x = 0; x < W; ++x) {
        sxr[x] = syr[x] = -1;
        for (const Offset& o : offs) {
          const int cx = x + o.dx, cy = y + o.dy;
          if (cx < 0 || cy < 0 || cx >= W || cy >= H) continue;
          if (accepted.at<std::uint8_t>(cy, cx)) {
            sxr[x] = static_cast<std::int16_t>(cx);
            syr[x] = static_cast<std::int16_t>(cy);
            break;
          }
        }
      }
    });
  } else {
    ForRows(threads, H, [&](int y) {
      for (int x = 0; x < W; ++x) {
        const bool v = state.at<std::uint8_t>(y, x) == kValidCode;
        src_x.at<std::int16_t>(y, x) = static_cast<std::int16_t>(v ? x : -1);
        src_y.at<std::int16_t>(y, x) = static_cast<std::int16_t>(v ? y : -1);
      }
    });
  }

  // 6. Disparity noise + re-quantisation, back to depth.
  cv::Mat depth(H, W, CV_32F, cv::Scalar(0));
  cv::Mat disp(H, W, CV_32F, cv::Scalar(0)), disp_exact(H, W, CV_32F, cv::Scalar(0));
  const std::uint64_t k_dn = ctx.Prefix(SensorStream::kDisparityNoise);
  const double zmin = cam.min_depth, zmax = cam.max_depth;
  ForRows(threads, H, [&](int y) {
    auto* zr = depth.ptr<float>(y);
    auto* dr = disp.ptr<float>(y);
    auto* er = disp_exact.ptr<float>(y);
    auto* rr = reason.ptr<std::uint8_t>(y);
    const float* z0r = z0.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      er[x] = z0r[x] > 0 ? static_cast<float>(fb / z0r[x]) : 0.0f;
      const int cx = src_x.at<std::int16_t>(y, x), cy = src_y.at<std::int16_t>(y, x);
      if (cx < 0) {
        const std::uint8_t s = state.at<std::uint8_t>(y, x);
        rr[x] = s != kValidCode ? s : static_cast<std::uint8_t>(DepthInvalid::kEdgeFilter);
        continue;
      }
      double d;
      if (fx.disparity_noise) {
        const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
        d = dc.at<float>(cy, cx) +
            sl.disparity_noise_px * NormalFromKey(CaptureContext::Key(k_dn, pix));
        if (fx.quantization) d = std::round(d / step) * step;
      } else {
        d = dq.at<float>(cy, cx);
      }
      const double z = d > 0 ? fb / d : 0.0;
      if (!(z >= zmin && z <= zmax)) {
        rr[x] = static_cast<std::uint8_t>(DepthInvalid::kOutOfRange);
        continue;
      }
      rr[x] = kValidCode;
      zr[x] = static_cast<float>(z);
      dr[x] = static_cast<float>(d);
    }
  });
  out.frame.image.depth = depth;
  out.disparity_measured = disp;
  out.disparity_exact = disp_exact;
}

}  // namespace sensor_internal
}  // namespace testbed
