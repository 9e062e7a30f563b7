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
#include <climits>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>
#include <vector>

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
  std::vector<std::int32_t> edges, dots, vdots, vpix, acc;
  std::vector<std::int64_t> sum, counts;
  std::vector<std::uint8_t> pacc;
  cv::Mat pts, theta, state, dc, dq, src_x, src_y, accepted;  // per-frame working images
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
  // Working images live in a per-thread scratch (none of them leaves this function), so
  // frames after the first reuse their memory.
  Scratch& scratch = ThreadScratch();
  const auto Zeroed = [](cv::Mat& m, int rows, int cols, int type) -> cv::Mat& {
    m.create(rows, cols, type);
    m.setTo(cv::Scalar(0));
    return m;
  };
  // 1. Projector shadow.
  if (fx.projector_shadow) {
    cv::Mat& pts = scratch.pts;
    PointsFromDepth(cam, z0, ctx.dirs, threads, pts);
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

  // Angle between the surface normal and the viewing ray, per pixel. Only read at pixels
  // whose reason is (still) valid, so only computed there (0 elsewhere).
  cv::Mat& theta = Zeroed(scratch.theta, H, W, CV_32F);
  ForRows(threads, H, [&](int y) {
    const auto* n = normals.ptr<cv::Vec3f>(y);
    const auto* r = reason.ptr<std::uint8_t>(y);
    auto* t = theta.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      if (r[x] != kValidCode) continue;
      const Eigen::Vector3f d = ctx.dirs.Dir(cam, x, y).normalized();
      const float c = std::fabs(n[x][0] * d.x() + n[x][1] * d.y() + n[x][2] * d.z());
      t[x] = std::acos(std::min(1.0f, c));
    }
  });

  // 2-4. Shift, axial noise, dropouts, disparity.
  cv::Mat& state = Zeroed(scratch.state, H, W, CV_8U);
  cv::Mat& dc = Zeroed(scratch.dc, H, W, CV_32F);
  cv::Mat& dq = Zeroed(scratch.dq, H, W, CV_32F);
  const KeyStream k_shift(ctx.Prefix(SensorStream::kLateralShift));
  const KeyStream k_axial(ctx.Prefix(SensorStream::kAxialNoise));
  const KeyStream k_graze(ctx.Prefix(SensorStream::kGrazingDropout));
  const double step = sl.disparity_step_px;
  const double g0 = sl.grazing_start_deg * M_PI / 180, g1 = sl.grazing_end_deg * M_PI / 180;
  const std::uint8_t* const reason0 = reason.ptr<std::uint8_t>(0);
  const std::size_t rstep = reason.step[0];
  const auto R = [&](int yy, int xx) { return reason0[yy * rstep + xx]; };
  const auto Z0 = [&](int yy, int xx) { return z0.ptr<float>(yy)[xx]; };
  // Shortcut, exact: an invalid pixel takes the reason of the pixel its shift lands on.
  // Its shift is s0 * n per axis with s0 = sigma_L(0) and |n| <= kZigguratMaxAbs < 13.8
  // (sim/sensor_random.h), so it lands within `reach` pixels
  // (clamped to the image); when every pixel there has its own reason, the result is that
  // reason whatever the draws, and they are skipped. `edges` counts pixels that differ
  // from their right or lower neighbour: a box without any is uniform.
  const double s0 = LateralSigmaNguyen(sl, 0.0);
  const int reach = std::isfinite(s0) && s0 * kZigguratMaxAbs < std::max(W, H)
                        ? static_cast<int>(std::ceil(s0 * kZigguratMaxAbs)) + 1
                        : std::max(W, H);
  std::vector<std::int32_t>& edges = scratch.edges;
  if (fx.lateral_noise) {
    IntegralOf<std::int32_t>(threads, W, H, [&](int xx, int yy) {
      const std::uint8_t c = R(yy, xx);
      return static_cast<std::int32_t>((xx + 1 < W && R(yy, xx + 1) != c) ||
                                       (yy + 1 < H && R(yy + 1, xx) != c));
    }, edges);
  }
  ForRows(threads, H, [&](int y) {
    auto* st = state.ptr<std::uint8_t>(y);
    auto* dcr = dc.ptr<float>(y);
    auto* dqr = dq.ptr<float>(y);
    const auto* ry = reason.ptr<std::uint8_t>(y);
    const float* ty = theta.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
      int sx = x, sy = y;
      double z;
      if (fx.lateral_noise) {
        if (ry[x] != kValidCode &&
            BoxSum(edges, W, std::max(0, x - reach), std::min(W - 1, x + reach),
                   std::max(0, y - reach), std::min(H - 1, y + reach)) == 0) {
          st[x] = ry[x];
          continue;
        }
        const double th = ry[x] == kValidCode ? ty[x] : 0.0;
        const double s = LateralSigmaNguyen(sl, th);
        const std::uint64_t kp = k_shift.Pixel(pix);
        const double fxs = x + s * ZigguratNormal(KeyStream::Sub(kp, 0));
        const double fys = y + s * ZigguratNormal(KeyStream::Sub(kp, 1));
        const double cxs = std::min<double>(W - 1, std::max(0.0, fxs));
        const double cys = std::min<double>(H - 1, std::max(0.0, fys));
        sx = static_cast<int>(std::lround(cxs));
        sy = static_cast<int>(std::lround(cys));
        const std::uint8_t rs = R(sy, sx);
        if (rs != kValidCode) {
          st[x] = rs;
          continue;
        }
        const int x0 = static_cast<int>(std::floor(cxs)), y0 = static_cast<int>(std::floor(cys));
        const int x1 = std::min(W - 1, x0 + 1), y1 = std::min(H - 1, y0 + 1);
        const double ax = cxs - x0, ay = cys - y0;
        const bool all = R(y0, x0) == kValidCode && R(y0, x1) == kValidCode &&
                         R(y1, x0) == kValidCode && R(y1, x1) == kValidCode;
        if (all) {
          z = (1 - ay) * ((1 - ax) * Z0(y0, x0) + ax * Z0(y0, x1)) +
              ay * ((1 - ax) * Z0(y1, x0) + ax * Z0(y1, x1));
        } else {
          z = Z0(sy, sx);
        }
      } else {
        const std::uint8_t rs = ry[x];
        if (rs != kValidCode) {
          st[x] = rs;
          continue;
        }
        z = Z0(y, x);
      }
      const double th = theta.ptr<float>(sy)[sx];
      if (fx.axial_noise) {
        z += AxialSigmaNguyen(sl, z, th) * ZigguratNormal(k_axial.Key(pix));
      }
      if (fx.grazing_dropout && th > g0) {
        const double prob = std::min(1.0, (th - g0) / (g1 - g0));
        if (UniformFromKey(k_graze.Key(pix)) < prob) {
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
  // Chosen source centre, -1 = none (every pixel is written below).
  cv::Mat& src_x = Zeroed(scratch.src_x, H, W, CV_16S);
  cv::Mat& src_y = Zeroed(scratch.src_y, H, W, CV_16S);
  if (fx.window_filter) {
    const cv::Mat& dots = CachedDots(sl, W, H);
    const int half = sl.window_size / 2;
    const int ws = 2 * half + 1;
    std::vector<float> wgt(ws * ws);
    for (int j = -half; j <= half; ++j) {
      for (int i = -half; i <= half; ++i) {
        const double r2 = i * i + j * j;
        wgt[(j + half) * ws + (i + half)] = static_cast<float>(r2 == 0 ? 1.0 : 1.0 / (1.44 * r2));
      }
    }
    // Window counts and sums from integral images. The disparity sum is exact: every valid
    // dq is an integer multiple of 2^e_min (e_min: the smallest float ulp among them), and
    // when all are below 2^(e_min + 40) every partial sum of a window (<= 961 terms) is an
    // integer below 2^50 units, exact in double in any order, so the integer sum times
    // 2^e_min equals the original row-major double sum bit for bit. Otherwise the original
    // direct summation is used.
    int e_min = INT_MAX, e_max = INT_MIN;
    {
      std::vector<int> row_min(H, INT_MAX), row_max(H, INT_MIN);
      ForRows(threads, H, [&](int y) {
        const auto* sr = state.ptr<std::uint8_t>(y);
        const float* qr = dq.ptr<float>(y);
        int lo = INT_MAX, hi = INT_MIN;
        for (int x = 0; x < W; ++x) {
          if (sr[x] != kValidCode || qr[x] == 0.0f) continue;
          int e;
          std::frexp(qr[x], &e);  // |q| in [2^(e-1), 2^e); a multiple of 2^(e-24)
          lo = std::min(lo, e - 24);
          hi = std::max(hi, e);
          if (!std::isfinite(qr[x])) hi = INT_MAX;
        }
        row_min[y] = lo;
        row_max[y] = hi;
      });
      for (int y = 0; y < H; ++y) {
        e_min = std::min(e_min, row_min[y]);
        e_max = std::max(e_max, row_max[y]);
      }
    }
    const bool exact_sums = e_max == INT_MIN || (e_max != INT_MAX && e_max - e_min <= 40);
    // Integral images: dots, valid dots, valid pixels, sum of dq / 2^e_min.
    std::vector<std::int32_t>&i_dots = scratch.dots, &i_vdots = scratch.vdots, &i_vpix = scratch.vpix;
    std::vector<std::int64_t>& i_sum = scratch.sum;
    bool packed_counts = false;
    if (exact_sums) {
      const int e0 = e_max == INT_MIN ? 0 : e_min;
      const double scale = std::ldexp(1.0, -e0);
      const auto D = [&](int xx, int yy) { return static_cast<std::int32_t>(dots.ptr<std::uint8_t>(yy)[xx]); };
      const auto V = [&](int xx, int yy) { return state.ptr<std::uint8_t>(yy)[xx] == kValidCode; };
      // One pass for the three counts (packed, each < 2^21 for images up to 2^21 pixels)
      // when they fit, plus the sum; separate integrals otherwise.
      IntegralOf<std::int64_t>(threads, W, H, [&](int xx, int yy) {
        return V(xx, yy) ? static_cast<std::int64_t>(static_cast<double>(dq.ptr<float>(yy)[xx]) * scale)
                         : std::int64_t{0};
      }, i_sum);
      if (static_cast<std::int64_t>(W) * H < (std::int64_t{1} << 21)) {
        packed_counts = true;
        IntegralOf<std::int64_t>(threads, W, H, [&](int xx, int yy) {
          const std::int64_t d = D(xx, yy), v = V(xx, yy);
          return d | (v ? d : 0) << 21 | v << 42;
        }, scratch.counts);
      } else {
        IntegralOf<std::int32_t>(threads, W, H, D, i_dots);
        IntegralOf<std::int32_t>(threads, W, H, [&](int xx, int yy) { return V(xx, yy) ? D(xx, yy) : 0; }, i_vdots);
        IntegralOf<std::int32_t>(threads, W, H, [&](int xx, int yy) { return static_cast<std::int32_t>(V(xx, yy)); }, i_vpix);
      }
      e_min = e0;
    }
    const double unit = std::ldexp(1.0, e_min == INT_MAX ? 0 : e_min);
    cv::Mat& accepted = Zeroed(scratch.accepted, H, W, CV_8U);
    const double ratio = sl.window_valid_ratio, inl = sl.window_inlier_px;
    ForRows(threads, H, [&](int y) {
      const auto* drow = dots.ptr<std::uint8_t>(y);
      const auto* strow = state.ptr<std::uint8_t>(y);
      auto* acc = accepted.ptr<std::uint8_t>(y);
      const int ya = std::max(0, y - half), yb = std::min(H - 1, y + half);
      for (int x = 0; x < W; ++x) {
        if (!drow[x] || strow[x] != kValidCode) continue;
        int n_dots = 0, n_valid = 0, n_pix = 0;
        double sum = 0;
        const int xa = std::max(0, x - half), xb = std::min(W - 1, x + half);
        if (exact_sums) {
          if (packed_counts) {
            // Box sums of packed fields: every field of every corner is < 2^21 and the box
            // values are non-negative, so the fields do not interfere.
            const std::int64_t c = BoxSum(scratch.counts, W, xa, xb, ya, yb);
            constexpr std::int64_t kMask = (std::int64_t{1} << 21) - 1;
            n_dots = static_cast<int>(c & kMask);
            n_valid = static_cast<int>((c >> 21) & kMask);
            n_pix = static_cast<int>(c >> 42);
          } else {
            n_dots = BoxSum(i_dots, W, xa, xb, ya, yb);
            n_valid = BoxSum(i_vdots, W, xa, xb, ya, yb);
            n_pix = BoxSum(i_vpix, W, xa, xb, ya, yb);
          }
          if (!(n_valid > n_dots / ratio)) continue;
          sum = static_cast<double>(BoxSum(i_sum, W, xa, xb, ya, yb)) * unit;
        } else {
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
        }
        const double mean = sum / n_pix;
        const double need = n_dots / ratio;
        // Rows stop once the decision is known: accepted as soon as n_in > need, rejected
        // once even all the unchecked valid dots could not get it there.
        int n_in = 0, left = n_valid;
        for (int yy = ya; yy <= yb && !(n_in > need) && n_in + left > need; ++yy) {
          const auto* dr = dots.ptr<std::uint8_t>(yy);
          const auto* sr = state.ptr<std::uint8_t>(yy);
          const float* qr = dq.ptr<float>(yy);
          const float* wr = &wgt[(yy - y + half) * ws + half];
          for (int xx = xa; xx <= xb; ++xx) {
            if (!dr[xx] || sr[xx] != kValidCode) continue;
            --left;
            if (std::fabs(qr[xx] - mean) * wr[xx - x] < inl) ++n_in;
          }
        }
        if (n_in > need) acc[x] = 1;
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
    // `accepted` with a zero border of rr pixels, so the search needs no bounds checks
    // (outside the image nothing is accepted, as in the bounds-checked search).
    const int PW = W + 2 * rr;
    std::vector<std::uint8_t>& pacc = scratch.pacc;
    pacc.assign(static_cast<std::size_t>(H + 2 * rr) * PW, 0);
    ForRows(threads, H, [&](int y) {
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
        threads, W, H, [&](int xx, int yy) { return static_cast<std::int32_t>(accepted.ptr<std::uint8_t>(yy)[xx]); },
        scratch.acc);
    ForRows(threads, H, [&](int y) {
      auto* sxr = src_x.ptr<std::int16_t>(y);
      auto* syr = src_y.ptr<std::int16_t>(y);
      const std::uint8_t* prow = &pacc[static_cast<std::size_t>(y + rr) * PW + rr];
      for (int x = 0; x < W; ++x) {
        sxr[x] = syr[x] = -1;
        if (BoxSum(i_acc, W, std::max(0, x - rr), std::min(W - 1, x + rr), std::max(0, y - rr),
                   std::min(H - 1, y + rr)) == 0) {
          continue;
        }
        const std::uint8_t* c = prow + x;
        for (std::size_t k = 0; k < n_offs; ++k) {
          if (c[lin[k]]) {
            sxr[x] = static_cast<std::int16_t>(x + offs[k].dx);
            syr[x] = static_cast<std::int16_t>(y + offs[k].dy);
            break;
          }
        }
      }
    });
  } else {
    ForRows(threads, H, [&](int y) {
      const auto* sr = state.ptr<std::uint8_t>(y);
      auto* sxr = src_x.ptr<std::int16_t>(y);
      auto* syr = src_y.ptr<std::int16_t>(y);
      for (int x = 0; x < W; ++x) {
        const bool v = sr[x] == kValidCode;
        sxr[x] = static_cast<std::int16_t>(v ? x : -1);
        syr[x] = static_cast<std::int16_t>(v ? y : -1);
      }
    });
  }

  // 6. Disparity noise + re-quantisation, back to depth.
  cv::Mat depth(H, W, CV_32F, cv::Scalar(0));
  cv::Mat disp(H, W, CV_32F, cv::Scalar(0)), disp_exact(H, W, CV_32F, cv::Scalar(0));
  const KeyStream k_dn(ctx.Prefix(SensorStream::kDisparityNoise));
  const double zmin = cam.min_depth, zmax = cam.max_depth;
  ForRows(threads, H, [&](int y) {
    auto* zr = depth.ptr<float>(y);
    auto* dr = disp.ptr<float>(y);
    auto* er = disp_exact.ptr<float>(y);
    auto* rr = reason.ptr<std::uint8_t>(y);
    const float* z0r = z0.ptr<float>(y);
    const auto* sxr = src_x.ptr<std::int16_t>(y);
    const auto* syr = src_y.ptr<std::int16_t>(y);
    const auto* str = state.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      er[x] = z0r[x] > 0 ? static_cast<float>(fb / z0r[x]) : 0.0f;
      const int cx = sxr[x], cy = syr[x];
      if (cx < 0) {
        const std::uint8_t s = str[x];
        rr[x] = s != kValidCode ? s : static_cast<std::uint8_t>(DepthInvalid::kEdgeFilter);
        continue;
      }
      double d;
      if (fx.disparity_noise) {
        const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
        d = dc.ptr<float>(cy)[cx] + sl.disparity_noise_px * ZigguratNormal(k_dn.Key(pix));
        if (fx.quantization) d = std::round(d / step) * step;
      } else {
        d = dq.ptr<float>(cy)[cx];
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
