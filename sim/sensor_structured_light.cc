// Structured light (Kinect v1 / PrimeSense), SENSORS.md section 1.
//
// Per pixel, in order (every draw keyed by its own stream, see SensorStream):
//   1. exact depth, normals, clean colour from the render; projector shadow by casting
//      the segment surface point -> projector centre (camera origin + b x) and checking
//      the projector frustum (the projector has the depth camera's intrinsics [design]);
//   2. SimKinect shift: (dx, dy) ~ N(0, sigma_L^2) with Nguyen's lateral sigma_L(theta)
//      (SimKinect uses a fixed 0.5 px); a shift that stays on the pixel's own surface
//      (tangent-plane test, surface_tolerance_px) keeps the pixel's exact depth; across a
//      depth edge, bilinear resampling of the exact depth where all four neighbours are
//      valid, nearest neighbour otherwise (so no blending with 0);
//   3. Nguyen axial noise on z (with axial_is_total its std is Nguyen's sigma less the
//      quantisation and disparity-noise parts, so the delivered total is Nguyen's),
//      grazing dropout (70 -> 85 deg linear), dark-surface dropout from the IR return
//      rho_ir cos(theta_p) (ir_ref_m / r_p)^2 of the projector's own light (rho_ir =
//      FrameGroundTruth::ir_reflectance; independent of the visible room light) and the
//      ambient IR knob;
//   4. disparity d = f b / z, quantised to 1/8 px;
//   5. the SimKinect window filter over a fixed dot pattern, as a gather: every valid
//      pixel is a window centre (as in SimKinect and a real correlator; the window counts
//      its dots) and is accepted when more than n / 1.2 of its window's dots are valid and
//      then more than n / 1.2 are inliers (|d - d_c - trend| w < 0.1, w = 1 / (1.44 r^2),
//      w = 1 at r = 0; d_c the centre's own disparity, trend its exact tangent plane:
//      SimKinect uses the window's mean, which erodes every depth edge, see AcceptCentre);
//      every pixel takes the nearest accepted centre within r^2 <= 9 (equidistant: one on
//      the pixel's own surface first, else the first in raster order), what SimKinect's
//      scatter with its fill weights gives; a pixel in projector shadow stays a shadow;
//   6. a pixel on its centre's surface takes its own noise-free disparity plus the
//      centre's axial noise, otherwise the centre's disparity; then
//      disparity noise N(0, (1/48 px)^2) on that unquantised disparity, then
//      re-quantisation to 1/8 px [departure: SimKinect adds it to the cm-rounded depth's
//      disparity with a +0.5 offset; on our unrounded depth that offset would only bias
//      the result by half a step]. Depth z = f b / d lies on the 1/8-px lattice.
#include <algorithm>
#include <cmath>
#include <atomic>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include "sim/sensor_internal.h"

namespace testbed {
namespace sensor_internal {
namespace {

constexpr std::uint8_t kValidCode = 0;

// The dot pattern and, for the window filter's inlier count, its dots as lists: dot k
// (row-major order) lies at column xs[k] of its row, and the dots of row y in columns
// [xa, xb] are k in [first[y (W + 1) + xa], first[y (W + 1) + xb + 1]).
struct DotIndex {
  cv::Mat dots;
  std::vector<std::int32_t> first;
  std::vector<std::int16_t> xs;
};

const DotIndex& CachedDots(const StructuredLightParams& p, int w, int h) {
  static std::mutex mu;
  static std::map<std::tuple<std::uint64_t, double, int, int>, std::unique_ptr<DotIndex>> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto& m = cache[{p.dot_seed, p.dot_density, w, h}];
  if (!m) {
    m = std::make_unique<DotIndex>();
    m->dots = DotPattern(p, w, h);
    m->first.resize(static_cast<std::size_t>(h) * (w + 1));
    std::int32_t k = 0;
    for (int y = 0; y < h; ++y) {
      const auto* row = m->dots.ptr<std::uint8_t>(y);
      std::int32_t* f = &m->first[static_cast<std::size_t>(y) * (w + 1)];
      for (int x = 0; x < w; ++x) {
        f[x] = k;
        if (row[x]) {
          m->xs.push_back(static_cast<std::int16_t>(x));
          ++k;
        }
      }
      f[w] = k;
    }
  }
  return *m;
}

std::atomic<bool> g_reference_window_filter{false};

struct Offset {
  int dx, dy, r2;
};

// (H+1) x (W+1) integral image I (row-major, I[y][x] = sum of v over [0, x) x [0, y)) of
// the integer v(x, y): rows in parallel, then column strips in parallel. Exact (integers).
// `I` is reused (a per-thread scratch buffer, so no page faults on every frame).
template <typename T, typename F>
const std::vector<T>& IntegralOf(int threads, int W, int H, const F& v, std::vector<T>& I) {
  const int IW = W + 1;
  I.resize(static_cast<std::size_t>(H + 1) * IW);
  std::fill_n(I.begin(), IW, T(0));
  ForRows(threads, H, [&](int y) {
    T* row = &I[static_cast<std::size_t>(y + 1) * IW];
    row[0] = 0;
    T a = 0;
    for (int x = 0; x < W; ++x) {
      a += v(x, y);
      row[x + 1] = a;
    }
  });
  constexpr int kStrip = 64;
  ForRows(threads, (IW + kStrip - 1) / kStrip, [&](int b) {
    const int xa = b * kStrip, xb = std::min(IW, xa + kStrip);
    for (int y = 2; y <= H; ++y) {
      T* row = &I[static_cast<std::size_t>(y) * IW];
      const T* prev = row - IW;
      for (int x = xa; x < xb; ++x) row[x] += prev[x];
    }
  });
  return I;
}

struct Scratch {
  std::vector<std::int32_t> edges, dots, vdots, acc;
  std::vector<std::int64_t> counts;
  std::vector<std::uint8_t> pacc;
  std::vector<float> dotq;  // per dot (DotIndex order): dq there, NaN where not valid
  cv::Mat pts, theta, state, dc, dq, src_x, src_y, accepted;  // per-frame working images
  cv::Mat gu, gv, dg;  // exact disparity gradient (px / px) and the noise-free disparity
};
Scratch& ThreadScratch() {
  thread_local Scratch s;
  return s;
}

// Sum of an IntegralOf image over [xa, xb] x [ya, yb] (inclusive).
template <typename T>
T BoxSum(const std::vector<T>& I, int W, int xa, int xb, int ya, int yb) {
  const std::size_t IW = static_cast<std::size_t>(W) + 1;
  const std::size_t t = ya * IW, b = (yb + 1) * IW;
  return I[b + xb + 1] - I[b + xa] - I[t + xb + 1] + I[t + xa];
}

const auto Zeroed = [](cv::Mat& m, int rows, int cols, int type) -> cv::Mat& {
  m.create(rows, cols, type);
  m.setTo(cv::Scalar(0));
  return m;
};

// SimKinect's window weights w = 1 / (1.44 r^2) (1 at the centre), row major.
std::vector<float> WindowWeights(int half) {
  const int ws = 2 * half + 1;
  std::vector<float> wgt(ws * ws);
  for (int j = -half; j <= half; ++j) {
    for (int i = -half; i <= half; ++i) {
      const double r2 = i * i + j * j;
      wgt[(j + half) * ws + (i + half)] = static_cast<float>(r2 == 0 ? 1.0 : 1.0 / (1.44 * r2));
    }
  }
  return wgt;
}

// Fill offsets within r^2 <= fill_radius2, nearest first (ties: raster order).
std::vector<Offset> FillOffsets(double fill_radius2, int* radius) {
  std::vector<Offset> offs;
  const int rr = static_cast<int>(std::floor(std::sqrt(fill_radius2)));
  for (int j = -rr; j <= rr; ++j) {
    for (int i = -rr; i <= rr; ++i) {
      if (i * i + j * j <= fill_radius2) offs.push_back({i, j, i * i + j * j});
    }
  }
  std::stable_sort(offs.begin(), offs.end(), [](const Offset& a, const Offset& b) {
    if (a.r2 != b.r2) return a.r2 < b.r2;
    if (a.dy != b.dy) return a.dy < b.dy;
    return a.dx < b.dx;
  });
  *radius = rr;
  return offs;
}

// How the window filter counts: the two counts packed in one integral when they fit.
struct WindowSums {
  bool packed_counts = false;
};

// The passes of one structured-light capture (steps 1-6 of the file comment). Working
// images live in a per-thread scratch (none of them leaves the capture), so frames after
// the first reuse their memory.
class StructuredLightPasses {
 public:
  StructuredLightPasses(const CaptureContext& ctx, SensorFrame& out)
      : ctx_(ctx), out_(out), sl_(ctx.preset->structured_light), fx_(ctx.preset->effects),
        cam_(ctx.cam), W_(cam_.intrinsics.width), H_(cam_.intrinsics.height),
        fb_((sl_.focal_px > 0 ? sl_.focal_px : cam_.intrinsics.fx) * sl_.baseline_m),
        threads_(ctx.options.threads), z0_(out.depth_exact), reason_(out.invalid_reason),
        scratch_(ThreadScratch()) {}

  void ProjectorShadow();     // 1: reason kProjectorShadow
  void ViewAngles();          // theta and the disparity gradient at the valid pixels
  void ShiftNoiseDropouts();  // 2-4: state, dc (exact disparity), dq (quantised)
  void WindowFilter();        // 5: src_x / src_y, each pixel's accepted centre (-1: none)
  void PassThroughCentres();  // 5 off: every valid pixel is its own centre
  void DisparityNoiseToDepth();  // 6: the measured depth and disparities into `out`

 private:
  std::uint8_t R(int y, int x) const { return reason_.ptr<std::uint8_t>(y)[x]; }
  // Whether exact-depth pixel (u, v) lies on the tangent plane of valid pixel (x, y)
  // (StructuredLightParams::surface_tolerance_px).
  bool SameSurface(int x, int y, int u, int v) const {
    const float zq = Z0(v, u);
    if (!(zq > 0)) return false;
    const double pred = fb_ / Z0(y, x) + gu_.ptr<float>(y)[x] * (u - x) + gv_.ptr<float>(y)[x] * (v - y);
    return std::fabs(fb_ / zq - pred) <= sl_.surface_tolerance_px;
  }
  // kDarkOrSpecular test of valid pixel (x, y) from the projector's irradiance.
  bool TooDark(int x, int y) const;
  float Z0(int y, int x) const { return z0_.ptr<float>(y)[x]; }
  // Step 2 at (x, y): the shifted source pixel and its (resampled) exact depth; false
  // with st[x] set when the pixel takes a reason instead.
  bool LateralShift(int x, int y, std::uint64_t pix, int reach, const KeyStream& k_shift,
                    std::uint8_t* st, int* sx, int* sy, double* z) const;
  // Steps 3-4 at (x, y) from the source pixel's angle and albedo.
  void MeasurePixel(int x, std::uint64_t pix, int sx, int sy, double z, const KeyStream& k_axial,
                    const KeyStream& k_graze, std::uint8_t* st, float* dcr, float* dqr,
                    float* dgr) const;
  WindowSums BuildWindowIntegrals(const cv::Mat& dots);
  bool AcceptCentre(int x, int y, int half, const DotIndex& dots, const WindowSums& sums,
                    const std::vector<float>& wgt) const;
  // The same decision by a scan of every window pixel (the equivalence test's reference).
  bool AcceptCentreReference(int x, int y, int half, const cv::Mat& dots,
                             const WindowSums& sums, const std::vector<float>& wgt) const;
  // Counts of the window at (x, y); false when too few of its dots are valid.
  bool EnoughValidDots(int x, int y, int half, const WindowSums& sums, int* n_dots,
                       int* n_valid) const;
  void NearestCentres(const cv::Mat& accepted);

  const CaptureContext& ctx_;
  SensorFrame& out_;
  const StructuredLightParams& sl_;
  const SensorEffects& fx_;
  const CameraSpec& cam_;
  const int W_, H_;
  const double fb_;
  const int threads_;
  const cv::Mat& z0_;
  cv::Mat& reason_;
  Scratch& scratch_;
  cv::Mat& theta_ = scratch_.theta;
  cv::Mat& state_ = scratch_.state;
  cv::Mat& dc_ = scratch_.dc;
  cv::Mat& dq_ = scratch_.dq;
  cv::Mat& src_x_ = scratch_.src_x;
  cv::Mat& src_y_ = scratch_.src_y;
  cv::Mat& gu_ = scratch_.gu;
  cv::Mat& gv_ = scratch_.gv;
  cv::Mat& dg_ = scratch_.dg;
};

void StructuredLightPasses::ProjectorShadow() {
  const int W = W_, H = H_;
  cv::Mat& pts = scratch_.pts;
  PointsFromDepth(cam_, z0_, ctx_.dirs, threads_, pts);
  const cv::Mat occ =
      ctx_.renderer->Occluded(cam_, pts, Eigen::Vector3d(sl_.baseline_m, 0, 0), threads_);
  const CameraIntrinsics& in = cam_.intrinsics;
  // Toe-in rotation about y taking the projector's axis (-b, 0, z_c) to +z.
  const double toe = sl_.projector_converge_m > 0 ? std::atan2(sl_.baseline_m, sl_.projector_converge_m) : 0.0;
  const double ct = std::cos(toe), st = std::sin(toe);
  const double pfx = in.fx / sl_.projector_fov_scale, pfy = in.fy / sl_.projector_fov_scale;
  ForRows(threads_, H, [&](int y) {
    const auto* p = pts.ptr<cv::Vec3f>(y);
    const auto* o = occ.ptr<std::uint8_t>(y);
    auto* r = reason_.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      if (r[x] != kValidCode) continue;
      const double Xp = p[x][0] - sl_.baseline_m, Y = p[x][1], Zc = p[x][2];
      const double X = toe != 0.0 ? Xp * ct + Zc * st : Xp;
      const double Z = toe != 0.0 ? -Xp * st + Zc * ct : Zc;
      const double up = Z > 0 ? pfx * X / Z + in.cx : -1e9, vp = Z > 0 ? pfy * Y / Z + in.cy : -1e9;
      const double m = sl_.projector_margin_px;
      const bool outside =
          !(up >= -0.5 - m && up < W - 0.5 + m && vp >= -0.5 - m && vp < H - 0.5 + m);
      if (o[x] || outside) r[x] = static_cast<std::uint8_t>(DepthInvalid::kProjectorShadow);
    }
  });
}

// Angle between the surface normal and the viewing ray, per pixel. Only read at pixels
// whose reason is (still) valid, so only computed there (0 elsewhere).
// The disparity gradient: on the plane n . X = h through the pixel's point X = z dir,
// 1 / z = n . (u', v', 1) / h, so d = f b / z is affine in the pixel with
// (dd/du, dd/dv) = f b (n_x / fx, n_y / fy) / h (pinhole; near-pinhole lenses: approximate).
void StructuredLightPasses::ViewAngles() {
  const cv::Mat& normals = out_.frame.gt.normals;
  Zeroed(theta_, H_, W_, CV_32F);
  Zeroed(gu_, H_, W_, CV_32F);
  Zeroed(gv_, H_, W_, CV_32F);
  const double fx = cam_.intrinsics.fx, fy = cam_.intrinsics.fy;
  ForRows(threads_, H_, [&](int y) {
    const auto* n = normals.ptr<cv::Vec3f>(y);
    const auto* r = reason_.ptr<std::uint8_t>(y);
    auto* t = theta_.ptr<float>(y);
    auto* gu = gu_.ptr<float>(y);
    auto* gv = gv_.ptr<float>(y);
    for (int x = 0; x < W_; ++x) {
      if (r[x] != kValidCode) continue;
      const Eigen::Vector3f dir = ctx_.dirs.Dir(cam_, x, y);
      const Eigen::Vector3f d = dir.normalized();
      const float c = std::fabs(n[x][0] * d.x() + n[x][1] * d.y() + n[x][2] * d.z());
      t[x] = std::acos(std::min(1.0f, c));
      const double h = Z0(y, x) * (n[x][0] * dir.x() + n[x][1] * dir.y() + n[x][2] * dir.z());
      const double a = std::fabs(h) > 1e-9 ? fb_ / h : 0.0;
      // A surface seen edge-on has no usable tangent plane: a huge gradient (no pixel
      // shares it) rather than an infinite one.
      gu[x] = static_cast<float>(std::clamp(a * n[x][0] / fx, -1e6, 1e6));
      gv[x] = static_cast<float>(std::clamp(a * n[x][1] / fy, -1e6, 1e6));
      if (!(std::fabs(h) > 1e-9)) gu[x] = gv[x] = 1e6f;
    }
  });
}

bool StructuredLightPasses::TooDark(int x, int y) const {
  const Eigen::Vector3f dir = ctx_.dirs.Dir(cam_, x, y);
  const float z = Z0(y, x);
  const Eigen::Vector3d to_proj(sl_.baseline_m - dir.x() * z, -dir.y() * z, -z);
  const double r2 = to_proj.squaredNorm();
  const cv::Vec3f& n = out_.frame.gt.normals.ptr<cv::Vec3f>(y)[x];
  const double cos_p = std::fabs(n[0] * to_proj.x() + n[1] * to_proj.y() + n[2] * to_proj.z()) /
                       std::sqrt(r2);
  const double irradiance = cos_p * sl_.ir_ref_m * sl_.ir_ref_m / r2;
  const cv::Mat& ir = out_.frame.gt.ir_reflectance;
  const double rho = ir.empty() ? 1.0 : ir.ptr<float>(y)[x];
  return rho * irradiance < sl_.ir_return_min ||
         irradiance < sl_.ir_min_contrast * sl_.ambient_ir;
}

bool StructuredLightPasses::LateralShift(int x, int y, std::uint64_t pix, int reach,
                                         const KeyStream& k_shift, std::uint8_t* st, int* sx,
                                         int* sy, double* z) const {
  const int W = W_, H = H_;
  const std::uint8_t rxy = R(y, x);
  if (rxy != kValidCode &&
      BoxSum(scratch_.edges, W, std::max(0, x - reach), std::min(W - 1, x + reach),
             std::max(0, y - reach), std::min(H - 1, y + reach)) == 0) {
    st[x] = rxy;
    return false;
  }
  const double th = rxy == kValidCode ? theta_.ptr<float>(y)[x] : 0.0;
  const double s = LateralSigmaNguyen(sl_, th);
  const std::uint64_t kp = k_shift.Pixel(pix);
  const double fxs = x + s * ZigguratNormal(KeyStream::Sub(kp, 0));
  const double fys = y + s * ZigguratNormal(KeyStream::Sub(kp, 1));
  const double cxs = std::min<double>(W - 1, std::max(0.0, fxs));
  const double cys = std::min<double>(H - 1, std::max(0.0, fys));
  *sx = static_cast<int>(std::lround(cxs));
  *sy = static_cast<int>(std::lround(cys));
  const std::uint8_t rs = R(*sy, *sx);
  if (rs != kValidCode) {
    st[x] = rs;
    return false;
  }
  if (rxy == kValidCode && SameSurface(x, y, *sx, *sy)) {
    // The shift stays on the pixel's surface: the window measures that surface here.
    *sx = x;
    *sy = y;
    *z = Z0(y, x);
    return true;
  }
  const int x0 = static_cast<int>(std::floor(cxs)), y0 = static_cast<int>(std::floor(cys));
  const int x1 = std::min(W - 1, x0 + 1), y1 = std::min(H - 1, y0 + 1);
  const double ax = cxs - x0, ay = cys - y0;
  const bool all = R(y0, x0) == kValidCode && R(y0, x1) == kValidCode &&
                   R(y1, x0) == kValidCode && R(y1, x1) == kValidCode;
  if (all) {
    *z = (1 - ay) * ((1 - ax) * Z0(y0, x0) + ax * Z0(y0, x1)) +
         ay * ((1 - ax) * Z0(y1, x0) + ax * Z0(y1, x1));
  } else {
    *z = Z0(*sy, *sx);
  }
  return true;
}

void StructuredLightPasses::MeasurePixel(int x, std::uint64_t pix, int sx, int sy, double z,
                                         const KeyStream& k_axial, const KeyStream& k_graze,
                                         std::uint8_t* st, float* dcr, float* dqr,
                                         float* dgr) const {
  const double th = theta_.ptr<float>(sy)[sx];
  const double z_clean = z;
  if (fx_.axial_noise) {
    z += AxialDrawSigma(sl_, fb_ / sl_.baseline_m, z, th) * ZigguratNormal(k_axial.Key(pix));
  }
  (void)k_graze;  // the grazing dropout acts on the output (DisparityNoiseToDepth)
  if (fx_.dark_dropout && TooDark(sx, sy)) {
    st[x] = static_cast<std::uint8_t>(DepthInvalid::kDarkOrSpecular);
    return;
  }
  if (!(z > 0)) {
    st[x] = static_cast<std::uint8_t>(DepthInvalid::kOutOfRange);
    return;
  }
  const double d = fb_ / z;
  const double step = sl_.disparity_step_px;
  st[x] = kValidCode;
  dcr[x] = static_cast<float>(d);
  dgr[x] = static_cast<float>(fb_ / z_clean);
  // The window filter judges the noise-free lattice disparity, as SimKinect's does (its
  // noise comes after the filter): the axial noise rides on the centre's dc.
  const double d_clean = fb_ / z_clean;
  dqr[x] = static_cast<float>(fx_.quantization ? std::round(d_clean / step) * step : d_clean);
}

void StructuredLightPasses::ShiftNoiseDropouts() {
  const int W = W_, H = H_;
  Zeroed(state_, H, W, CV_8U);
  Zeroed(dc_, H, W, CV_32F);
  Zeroed(dq_, H, W, CV_32F);
  Zeroed(dg_, H, W, CV_32F);
  const KeyStream k_shift(ctx_.Prefix(SensorStream::kLateralShift));
  const KeyStream k_axial(ctx_.Prefix(SensorStream::kAxialNoise));
  const KeyStream k_graze(ctx_.Prefix(SensorStream::kGrazingDropout));
  // Shortcut, exact: an invalid pixel takes the reason of the pixel its shift lands on.
  // Its shift is s0 * n per axis with s0 = sigma_L(0) and |n| <= kZigguratMaxAbs < 13.8
  // (sim/sensor_random.h), so it lands within `reach` pixels
  // (clamped to the image); when every pixel there has its own reason, the result is that
  // reason whatever the draws, and they are skipped. `edges` counts pixels that differ
  // from their right or lower neighbour: a box without any is uniform.
  const double s0 = LateralSigmaNguyen(sl_, 0.0);
  const int reach = std::isfinite(s0) && s0 * kZigguratMaxAbs < std::max(W, H)
                        ? static_cast<int>(std::ceil(s0 * kZigguratMaxAbs)) + 1
                        : std::max(W, H);
  if (fx_.lateral_noise) {
    IntegralOf<std::int32_t>(threads_, W, H, [&](int xx, int yy) {
      const std::uint8_t c = R(yy, xx);
      return static_cast<std::int32_t>((xx + 1 < W && R(yy, xx + 1) != c) ||
                                       (yy + 1 < H && R(yy + 1, xx) != c));
    }, scratch_.edges);
  }
  ForRows(threads_, H, [&](int y) {
    auto* st = state_.ptr<std::uint8_t>(y);
    auto* dcr = dc_.ptr<float>(y);
    auto* dqr = dq_.ptr<float>(y);
    auto* dgr = dg_.ptr<float>(y);
    const auto* ry = reason_.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
      int sx = x, sy = y;
      double z;
      if (fx_.lateral_noise) {
        if (!LateralShift(x, y, pix, reach, k_shift, st, &sx, &sy, &z)) continue;
      } else {
        const std::uint8_t rs = ry[x];
        if (rs != kValidCode) {
          st[x] = rs;
          continue;
        }
        z = Z0(y, x);
      }
      MeasurePixel(x, pix, sx, sy, z, k_axial, k_graze, st, dcr, dqr, dgr);
    }
  });
}

// Window counts from integral images: dots and valid dots (packed into one integral when
// the image has fewer than 2^21 pixels; separate ones otherwise).
WindowSums StructuredLightPasses::BuildWindowIntegrals(const cv::Mat& dots) {
  const int W = W_, H = H_;
  const auto D = [&](int xx, int yy) { return static_cast<std::int32_t>(dots.ptr<std::uint8_t>(yy)[xx]); };
  const auto V = [&](int xx, int yy) { return state_.ptr<std::uint8_t>(yy)[xx] == kValidCode; };
  WindowSums sums;
  if (static_cast<std::int64_t>(W) * H < (std::int64_t{1} << 21)) {
    sums.packed_counts = true;
    IntegralOf<std::int64_t>(threads_, W, H, [&](int xx, int yy) {
      const std::int64_t d = D(xx, yy), v = V(xx, yy);
      return d | (v ? d : 0) << 21;
    }, scratch_.counts);
  } else {
    IntegralOf<std::int32_t>(threads_, W, H, D, scratch_.dots);
    IntegralOf<std::int32_t>(threads_, W, H, [&](int xx, int yy) { return V(xx, yy) ? D(xx, yy) : 0; }, scratch_.vdots);
  }
  return sums;
}

// Whether the valid pixel (x, y) is accepted as a window centre (every pixel is one, as
// in SimKinect and in a real correlator; the counts are of the window's dots): more than
// n / ratio of its window's dots valid, then more than n / ratio of them inliers,
// |d - d_c - trend| w < window_inlier_px with d_c the centre's own disparity and trend the
// centre's exact tangent plane (gradient gu, gv). A window straddling a depth edge is
// judged against the surface it is centred on [design; SimKinect compares with the
// window's plain mean, which a 10 px disparity jump in 1 / 9 of the window moves by
// 1.1 px, so every centre within ~5 px of an edge fails and the edge erodes; the plain
// mean also rejects every window on a plane slanted past ~70 deg].
bool StructuredLightPasses::EnoughValidDots(int x, int y, int half, const WindowSums& sums,
                                            int* n_dots, int* n_valid) const {
  const int W = W_, H = H_;
  const int ya = std::max(0, y - half), yb = std::min(H - 1, y + half);
  const int xa = std::max(0, x - half), xb = std::min(W - 1, x + half);
  if (sums.packed_counts) {
    // Box sums of packed fields: every field of every corner is < 2^21 and the box
    // values are non-negative, so the fields do not interfere.
    const std::int64_t c = BoxSum(scratch_.counts, W, xa, xb, ya, yb);
    constexpr std::int64_t kMask = (std::int64_t{1} << 21) - 1;
    *n_dots = static_cast<int>(c & kMask);
    *n_valid = static_cast<int>((c >> 21) & kMask);
  } else {
    *n_dots = BoxSum(scratch_.dots, W, xa, xb, ya, yb);
    *n_valid = BoxSum(scratch_.vdots, W, xa, xb, ya, yb);
  }
  return *n_valid > *n_dots / sl_.window_valid_ratio;
}

// The inlier count visits only the window's dots (DotIndex), whose disparity (NaN where
// not valid) sits in one array; the decision is AcceptCentreReference's: the total count
// of inliers against n_dots / ratio, the early exits being exact.
bool StructuredLightPasses::AcceptCentre(int x, int y, int half, const DotIndex& dots,
                                         const WindowSums& sums,
                                         const std::vector<float>& wgt) const {
  const int W = W_, H = H_;
  const int ws = 2 * half + 1;
  int n_dots = 0, n_valid = 0;
  if (!EnoughValidDots(x, y, half, sums, &n_dots, &n_valid)) return false;
  const int ya = std::max(0, y - half), yb = std::min(H - 1, y + half);
  const int xa = std::max(0, x - half), xb = std::min(W - 1, x + half);
  const double inl = sl_.window_inlier_px;
  const double gx = gu_.ptr<float>(y)[x], gy = gv_.ptr<float>(y)[x];
  const double qc = dq_.ptr<float>(y)[x];
  const double need = n_dots / sl_.window_valid_ratio;
  const float* dotq = scratch_.dotq.data();
  const std::int16_t* xs = dots.xs.data();
  int n_in = 0, left = n_valid;
  for (int yy = ya; yy <= yb && !(n_in > need) && n_in + left > need; ++yy) {
    const std::int32_t* f = &dots.first[static_cast<std::size_t>(yy) * (W + 1)];
    const int k1 = f[xb + 1];
    const float* wr = &wgt[(yy - y + half) * ws + half];
    for (int k = f[xa]; k < k1; ++k) {
      const float q = dotq[k];
      if (std::isnan(q)) continue;
      --left;
      const int xx = xs[k];
      const double trend = gx * (xx - x) + gy * (yy - y);
      if (std::fabs(q - trend - qc) * wr[xx - x] < inl) ++n_in;
    }
  }
  return n_in > need;
}

bool StructuredLightPasses::AcceptCentreReference(int x, int y, int half, const cv::Mat& dots,
                                                  const WindowSums& sums,
                                                  const std::vector<float>& wgt) const {
  const int W = W_, H = H_;
  const int ws = 2 * half + 1;
  const double inl = sl_.window_inlier_px;
  const int ya = std::max(0, y - half), yb = std::min(H - 1, y + half);
  const int xa = std::max(0, x - half), xb = std::min(W - 1, x + half);
  int n_dots = 0, n_valid = 0;
  if (!EnoughValidDots(x, y, half, sums, &n_dots, &n_valid)) return false;
  const double gx = gu_.ptr<float>(y)[x], gy = gv_.ptr<float>(y)[x];
  const double qc = dq_.ptr<float>(y)[x];
  const double need = n_dots / sl_.window_valid_ratio;
  int n_in = 0;
  for (int yy = ya; yy <= yb; ++yy) {
    const auto* dr = dots.ptr<std::uint8_t>(yy);
    const auto* sr = state_.ptr<std::uint8_t>(yy);
    const float* qr = dq_.ptr<float>(yy);
    const float* wr = &wgt[(yy - y + half) * ws + half];
    for (int xx = xa; xx <= xb; ++xx) {
      if (!dr[xx] || sr[xx] != kValidCode) continue;
      const double trend = gx * (xx - x) + gy * (yy - y);
      if (std::fabs(qr[xx] - trend - qc) * wr[xx - x] < inl) ++n_in;
    }
  }
  return n_in > need;
}

// Every pixel takes the nearest accepted centre within the fill radius (-1: none).
void StructuredLightPasses::NearestCentres(const cv::Mat& accepted) {
  const int W = W_, H = H_;
  int rr = 0;
  const std::vector<Offset> offs = FillOffsets(sl_.window_fill_radius2, &rr);
  // `accepted` with a zero border of rr pixels, so the search needs no bounds checks
  // (outside the image nothing is accepted, as in the bounds-checked search).
  const int PW = W + 2 * rr;
  std::vector<std::uint8_t>& pacc = scratch_.pacc;
  pacc.assign(static_cast<std::size_t>(H + 2 * rr) * PW, 0);
  ForRows(threads_, H, [&](int y) {
    std::copy_n(accepted.ptr<std::uint8_t>(y), W,
                &pacc[static_cast<std::size_t>(y + rr) * PW + rr]);
  });
  std::vector<std::ptrdiff_t> lin(offs.size());
  for (std::size_t k = 0; k < offs.size(); ++k) {
    lin[k] = static_cast<std::ptrdiff_t>(offs[k].dy) * PW + offs[k].dx;
  }
  const std::size_t n_offs = offs.size();
  // Pixels with no accepted centre in the offsets' bounding box take none (-1) directly.
  const std::vector<std::int32_t>& i_acc = IntegralOf<std::int32_t>(
      threads_, W, H, [&](int xx, int yy) { return static_cast<std::int32_t>(accepted.ptr<std::uint8_t>(yy)[xx]); },
      scratch_.acc);
  ForRows(threads_, H, [&](int y) {
    auto* sxr = src_x_.ptr<std::int16_t>(y);
    auto* syr = src_y_.ptr<std::int16_t>(y);
    const std::uint8_t* prow = &pacc[static_cast<std::size_t>(y + rr) * PW + rr];
    for (int x = 0; x < W; ++x) {
      sxr[x] = syr[x] = -1;
      if (BoxSum(i_acc, W, std::max(0, x - rr), std::min(W - 1, x + rr), std::max(0, y - rr),
                 std::min(H - 1, y + rr)) == 0) {
        continue;
      }
      const std::uint8_t* c = prow + x;
      std::size_t k = 0;
      while (k < n_offs && !c[lin[k]]) ++k;
      if (k == n_offs) continue;
      // Equidistant centres: one on the pixel's own surface first (else the first in
      // raster order), so a depth edge is not pulled towards the raster's first side.
      if (k > 0 && R(y, x) == kValidCode && !SameSurface(x, y, x + offs[k].dx, y + offs[k].dy)) {
        for (std::size_t t = k + 1; t < n_offs && offs[t].r2 == offs[k].r2; ++t) {
          if (c[lin[t]] && SameSurface(x, y, x + offs[t].dx, y + offs[t].dy)) {
            k = t;
            break;
          }
        }
      }
      sxr[x] = static_cast<std::int16_t>(x + offs[k].dx);
      syr[x] = static_cast<std::int16_t>(y + offs[k].dy);
    }
  });
}

void StructuredLightPasses::WindowFilter() {
  // Chosen source centre, -1 = none (every pixel is written below).
  Zeroed(src_x_, H_, W_, CV_16S);
  Zeroed(src_y_, H_, W_, CV_16S);
  const DotIndex& dots = CachedDots(sl_, W_, H_);
  const int half = sl_.window_size / 2;
  const std::vector<float> wgt = WindowWeights(half);
  const WindowSums sums = BuildWindowIntegrals(dots.dots);
  const bool reference = g_reference_window_filter.load();
  if (!reference) {
    std::vector<float>& dotq = scratch_.dotq;
    dotq.resize(dots.xs.size());
    ForRows(threads_, H_, [&](int y) {
      const auto* sr = state_.ptr<std::uint8_t>(y);
      const float* qr = dq_.ptr<float>(y);
      const std::int32_t* f = &dots.first[static_cast<std::size_t>(y) * (W_ + 1)];
      for (int k = f[0]; k < f[W_]; ++k) {
        const int x = dots.xs[k];
        dotq[k] = sr[x] == kValidCode ? qr[x] : std::numeric_limits<float>::quiet_NaN();
      }
    });
  }
  cv::Mat& accepted = Zeroed(scratch_.accepted, H_, W_, CV_8U);
  ForRows(threads_, H_, [&](int y) {
    const auto* strow = state_.ptr<std::uint8_t>(y);
    auto* acc = accepted.ptr<std::uint8_t>(y);
    for (int x = 0; x < W_; ++x) {
      if (strow[x] != kValidCode) continue;
      const bool a = reference ? AcceptCentreReference(x, y, half, dots.dots, sums, wgt)
                               : AcceptCentre(x, y, half, dots, sums, wgt);
      if (a) acc[x] = 1;
    }
  });
  NearestCentres(accepted);
}

void StructuredLightPasses::PassThroughCentres() {
  Zeroed(src_x_, H_, W_, CV_16S);
  Zeroed(src_y_, H_, W_, CV_16S);
  ForRows(threads_, H_, [&](int y) {
    const auto* sr = state_.ptr<std::uint8_t>(y);
    auto* sxr = src_x_.ptr<std::int16_t>(y);
    auto* syr = src_y_.ptr<std::int16_t>(y);
    for (int x = 0; x < W_; ++x) {
      const bool v = sr[x] == kValidCode;
      sxr[x] = static_cast<std::int16_t>(v ? x : -1);
      syr[x] = static_cast<std::int16_t>(v ? y : -1);
    }
  });
}

void StructuredLightPasses::DisparityNoiseToDepth() {
  const int W = W_, H = H_;
  const double fb = fb_, step = sl_.disparity_step_px;
  cv::Mat depth(H, W, CV_32F, cv::Scalar(0));
  cv::Mat disp(H, W, CV_32F, cv::Scalar(0)), disp_exact(H, W, CV_32F, cv::Scalar(0));
  const KeyStream k_dn(ctx_.Prefix(SensorStream::kDisparityNoise));
  const KeyStream k_graze(ctx_.Prefix(SensorStream::kGrazingDropout));
  const double g0 = sl_.grazing_start_deg * M_PI / 180, g1 = sl_.grazing_end_deg * M_PI / 180;
  const double zmin = cam_.min_depth_m, zmax = cam_.max_depth_m;
  ForRows(threads_, H, [&](int y) {
    auto* zr = depth.ptr<float>(y);
    auto* dr = disp.ptr<float>(y);
    auto* er = disp_exact.ptr<float>(y);
    auto* rr = reason_.ptr<std::uint8_t>(y);
    const float* z0r = z0_.ptr<float>(y);
    const auto* sxr = src_x_.ptr<std::int16_t>(y);
    const auto* syr = src_y_.ptr<std::int16_t>(y);
    const auto* str = state_.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      er[x] = z0r[x] > 0 ? static_cast<float>(fb / z0r[x]) : 0.0f;
      const int cx = sxr[x], cy = syr[x];
      // A pixel the projector does not light (after the shift) has no pattern of its own
      // to correlate: it stays a shadow, whatever centre is near (shadow width = geometry).
      if (cx < 0 || str[x] == static_cast<std::uint8_t>(DepthInvalid::kProjectorShadow)) {
        const std::uint8_t s = str[x];
        rr[x] = s != kValidCode ? s : static_cast<std::uint8_t>(DepthInvalid::kEdgeFilter);
        continue;
      }
      // The centre's disparity, or on the pixel's own surface its own noise-free
      // disparity plus the centre's noise (the window measures the surface here).
      double d = dc_.ptr<float>(cy)[cx];
      const bool own = (cx != x || cy != y) && str[x] == kValidCode &&
                       z0r[x] > 0 && SameSurface(x, y, cx, cy);
      // Grazing dropout [design, after V4R]: the correlation fails on the output pixel
      // with a probability rising from 0 at grazing_start_deg to 1 at grazing_end_deg
      // (after the window filter, so it thins a steep plane instead of emptying it).
      if (fx_.grazing_dropout) {
        const double th = own || (cx == x && cy == y) ? theta_.ptr<float>(y)[x] : theta_.ptr<float>(cy)[cx];
        const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
        if (th > g0 && UniformFromKey(k_graze.Key(pix)) < std::min(1.0, (th - g0) / (g1 - g0))) {
          rr[x] = static_cast<std::uint8_t>(DepthInvalid::kGrazingAngle);
          continue;
        }
      }
      if (own) d = dg_.ptr<float>(y)[x] + (d - dg_.ptr<float>(cy)[cx]);
      if (fx_.disparity_noise) {
        const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
        d += sl_.disparity_noise_px * ZigguratNormal(k_dn.Key(pix));
        if (fx_.quantization) d = std::round(d / step) * step;
      } else if (own) {
        if (fx_.quantization) d = std::round(d / step) * step;
      } else {
        d = dq_.ptr<float>(cy)[cx];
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
  out_.frame.image.depth = depth;
  out_.disparity_measured = disp;
  out_.disparity_exact = disp_exact;
}

}  // namespace

void SetReferenceWindowFilter(bool on) { g_reference_window_filter.store(on); }

void ApplyStructuredLight(const CaptureContext& ctx, SensorFrame& out) {
  StructuredLightPasses passes(ctx, out);
  if (ctx.preset->effects.projector_shadow) passes.ProjectorShadow();
  passes.ViewAngles();
  passes.ShiftNoiseDropouts();
  if (ctx.preset->effects.window_filter) {
    passes.WindowFilter();
  } else {
    passes.PassThroughCentres();
  }
  passes.DisparityNoiseToDepth();
}

}  // namespace sensor_internal
}  // namespace testbed
