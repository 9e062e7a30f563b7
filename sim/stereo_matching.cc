// Faithful stereo: IR pair + fixed dot pattern + OpenCV StereoSGBM (sim/stereo_matching.h).
#include "sim/stereo_matching.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "core/parallel.h"
#include "core/random.h"
#include "sim/renderer.h"
#include "sim/sim_json.h"

namespace testbed {
namespace {

// DepthInvalid codes of sim/sensor.h (kept numerically identical).
constexpr std::uint8_t kReasonValid = 0, kReasonNoSurface = 1, kReasonOutOfRange = 2,
                       kReasonStereoMismatch = 6;
constexpr std::uint64_t kStreamIrNoise = 0x57E0;

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The emitter's fixed dot image (CV_32F in [0, 1], the left camera's intrinsics):
// Gaussian dots of radius dot_radius_px at positions from RandomStream(pattern_seed).
cv::Mat DotPattern(const CameraIntrinsics& in, const StereoMatchParams& p) {
  cv::Mat pat = cv::Mat::zeros(in.height, in.width, CV_32F);
  const double area = static_cast<double>(in.width) * in.height / (1280.0 * 720.0);
  const int n = static_cast<int>(std::lround(p.dots_at_1280x720 * area));
  RandomStream rng(p.pattern_seed);
  const double s = std::max(0.3, p.dot_radius_px);
  const int R = static_cast<int>(std::ceil(2.5 * s));
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform(-0.5, in.width - 0.5), v = rng.Uniform(-0.5, in.height - 0.5);
    const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
    for (int y = v0 - R; y <= v0 + R + 1; ++y) {
      if (y < 0 || y >= in.height) continue;
      float* row = pat.ptr<float>(y);
      for (int x = u0 - R; x <= u0 + R + 1; ++x) {
        if (x < 0 || x >= in.width) continue;
        const double d2 = (x - u) * (x - u) + (y - v) * (y - v);
        row[x] = std::max(row[x], static_cast<float>(std::exp(-0.5 * d2 / (s * s))));
      }
    }
  }
  return pat;
}

float Bilinear(const cv::Mat& m, double u, double v) {
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= m.cols || y0 + 1 >= m.rows) return 0.f;
  const float a = static_cast<float>(u - x0), b = static_cast<float>(v - y0);
  const float* r0 = m.ptr<float>(y0);
  const float* r1 = m.ptr<float>(y0 + 1);
  return (1 - b) * ((1 - a) * r0[x0] + a * r0[x0 + 1]) + b * ((1 - a) * r1[x0] + a * r1[x0 + 1]);
}

// Greyscale IR image of one camera: render grey + dots where the emitter sees the point
// (shadow map: the emitter's own depth) + keyed noise. emitter_x_in_cam: the emitter's
// x offset in this camera's frame (same orientation).
cv::Mat IrImage(const cv::Mat& color, const cv::Mat& depth, const CameraIntrinsics& in,
                const cv::Mat* pattern, const cv::Mat* emitter_depth, double emitter_x_in_cam,
                const StereoMatchParams& p, std::uint64_t noise_key) {
  cv::Mat grey;
  cv::cvtColor(color, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F, 1.0 / 255.0);
  cv::Mat out(grey.size(), CV_8U);
  cv::parallel_for_(cv::Range(0, grey.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* g = grey.ptr<float>(y);
      const float* z = depth.ptr<float>(y);
      std::uint8_t* o = out.ptr<std::uint8_t>(y);
      for (int x = 0; x < grey.cols; ++x) {
        double v = g[x];
        if (pattern && z[x] > 0) {
          // Point in this camera, then in the emitter (translated by emitter_x_in_cam).
          const double X = (x - in.cx) / in.fx * z[x] - emitter_x_in_cam;
          const double Y = (y - in.cy) / in.fy * z[x];
          const double Z = z[x];
          const double ue = in.fx * X / Z + in.cx, ve = in.fy * Y / Z + in.cy;
          const int ui = static_cast<int>(std::lround(ue)), vi = static_cast<int>(std::lround(ve));
          if (ui >= 0 && vi >= 0 && ui < in.width && vi < in.height) {
            const float ze = emitter_depth->at<float>(vi, ui);
            // Lit if the emitter's first surface along that pixel is this point.
            if (ze > 0 && Z <= ze * 1.01 + 0.005) v += p.dot_intensity * Bilinear(*pattern, ue, ve);
          }
        }
        if (p.ir_noise_sigma > 0) {
          const std::uint64_t idx = static_cast<std::uint64_t>(y) * grey.cols + x;
          v += p.ir_noise_sigma * NormalFromKey(HashKey({noise_key, idx}));
        }
        o[x] = static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
      }
    }
  });
  return out;
}

// StereoSGBM over the pair: the search range from the sensor's range (min_disparity,
// num_disparities), P1 / P2, and the left padding; returns the CV_16S disparity (x16) of
// the unpadded image and the minimum disparity searched.
cv::Mat MatchPair(const cv::Mat& left_img, const cv::Mat& right_img, const CameraSpec& left,
                  double fb, const StereoMatchParams& params, int* min_disp_out) {
  const int W = left.intrinsics.width, H = left.intrinsics.height;
  // The search range covers the sensor's depth range: disparities from f b / z_max
  // (min_disparity, unless given) to f b / z_min (num_disparities = 0), at most W / 2.
  int min_disp = params.min_disparity;
  if (params.auto_min_disparity && std::isfinite(left.max_depth_m) && left.max_depth_m > 0) {
    min_disp = std::max(0, static_cast<int>(std::floor(fb / left.max_depth_m)) - 1);
  }
  int num_disp = params.num_disparities;
  if (num_disp == 0) {
    const double dmax = fb / std::max(left.min_depth_m, 1e-3) + 1 - min_disp;
    num_disp = static_cast<int>(std::ceil(dmax / 16.0)) * 16;
    num_disp = std::max(16, std::min(num_disp, (W / 2) / 16 * 16));
  }
  int mode = cv::StereoSGBM::MODE_HH;
  switch (params.mode) {
    case StereoMatchParams::Mode::kSgbm: mode = cv::StereoSGBM::MODE_SGBM; break;
    case StereoMatchParams::Mode::kHh: mode = cv::StereoSGBM::MODE_HH; break;
    case StereoMatchParams::Mode::kSgbm3Way: mode = cv::StereoSGBM::MODE_SGBM_3WAY; break;
    case StereoMatchParams::Mode::kHh4: mode = cv::StereoSGBM::MODE_HH4; break;
  }
  // P1 / P2 = 0: OpenCV's recommendation for the grey (1-channel) pair,
  // 8 cn block^2 and 32 cn block^2.
  const int bs2 = params.block_size * params.block_size;
  const bool recommended = params.p1 == 0 && params.p2 == 0;
  const int p1 = recommended ? 8 * bs2 : params.p1;
  const int p2 = recommended ? 32 * bs2 : params.p2;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      min_disp, num_disp, params.block_size, p1, p2,
      params.disp12_max_diff, params.pre_filter_cap, params.uniqueness_ratio,
      params.speckle_window_size, params.speckle_range, mode);
  // SGBM leaves the leftmost min + num disparities columns unmatched (the search would
  // leave the right image). Pad both images on the left by that much (black): a pixel is
  // then matched wherever its true match lies inside the right image, as a matcher with
  // a per-pixel search range does.
  const int pad = min_disp + num_disp;
  cv::Mat left_pad, right_pad, disp_pad;
  cv::copyMakeBorder(left_img, left_pad, 0, 0, pad, 0, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::copyMakeBorder(right_img, right_pad, 0, 0, pad, 0, cv::BORDER_CONSTANT, cv::Scalar(0));
  sgbm->compute(left_pad, right_pad, disp_pad);
  *min_disp_out = min_disp;
  return disp_pad(cv::Rect(pad, 0, W, H)).clone();
}


// Sub-pixel offset in [-0.5, 0.5] of the peak through scores (cm, c0, cp) at -1, 0, +1
// (c0 the largest): a parabola, or an equiangular line fit (a symmetric V, less biased
// for a correlation peak that is sharper than a parabola).
double PeakOffset(double cm, double c0, double cp, StereoMatchParams::Subpixel mode) {
  double delta = 0;
  if (mode == StereoMatchParams::Subpixel::kZnccParabola) {
    const double den = cm - 2 * c0 + cp;
    delta = den < 0 ? (cm - cp) / (2 * den) : 0.0;
  } else {
    const double den = 2 * (c0 - std::min(cm, cp));
    delta = den > 0 ? (cp - cm) / den : 0.0;
  }
  return std::clamp(delta, -0.5, 0.5);
}

// One row of the ZNCC stage: scores at d0-1, d0, d0+1 (d0 moved by one towards a higher
// neighbour at most once), the peak fit, into out (px). Returns the pixels refined.
int RefineRow(int y, const cv::Mat& lf, const cv::Mat& rf, const cv::Mat& lsum, const cv::Mat& lsum2,
              const cv::Mat& rsum, const cv::Mat& rsum2, const std::int16_t* d16, int r,
              const StereoMatchParams& p, float* out) {
  const int W = lf.cols, H = lf.rows;
  if (y - r < 0 || y + r >= H) return 0;
  const double n = (2.0 * r + 1) * (2.0 * r + 1);
  const float* ls = lsum.ptr<float>(y);
  const float* ls2 = lsum2.ptr<float>(y);
  const float* rs = rsum.ptr<float>(y);
  const float* rs2 = rsum2.ptr<float>(y);
  int refined = 0;
  for (int x = r; x + r < W; ++x) {
    if (d16[x] <= 0) continue;
    int d0 = static_cast<int>(std::lround(d16[x] / 16.0));
    const double var_l = n * ls2[x] - static_cast<double>(ls[x]) * ls[x];
    if (!(var_l > 0)) continue;
    double c[3] = {0, 0, 0};
    bool ok = false;
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (d0 - 1 < 1 || x - d0 - 1 - r < 0) break;
      // sum L R at d0-1, d0, d0+1: integers below 2^24, exact in float in any order.
      float s[3] = {0.f, 0.f, 0.f};
      for (int wy = -r; wy <= r; ++wy) {
        const float* lrow = lf.ptr<float>(y + wy) + x;
        const float* rrow = rf.ptr<float>(y + wy) + x - d0;
        for (int k = -r; k <= r; ++k) {
          const float a = lrow[k];
          s[0] += a * rrow[k + 1];
          s[1] += a * rrow[k];
          s[2] += a * rrow[k - 1];
        }
      }
      ok = true;
      for (int j = 0; j < 3; ++j) {
        const int xr = x - (d0 - 1 + j);
        const double var_r = n * rs2[xr] - static_cast<double>(rs[xr]) * rs[xr];
        if (!(var_r > 0)) { ok = false; break; }
        c[j] = (n * static_cast<double>(s[j]) - static_cast<double>(ls[x]) * rs[xr]) / std::sqrt(var_l * var_r);
      }
      if (!ok) break;
      if (c[1] >= c[0] && c[1] >= c[2]) break;
      ok = false;
      d0 += c[2] > c[0] ? 1 : -1;
    }
    // A weak peak (a window of little texture: noise decides) or one more than 1 px from
    // SGBM's (a different match) keeps SGBM's aggregated value.
    if (!ok || c[1] < p.subpixel_min_score) continue;
    const double fit = d0 + PeakOffset(c[0], c[1], c[2], p.subpixel);
    if (std::fabs(fit - d16[x] / 16.0) > 1.0) continue;
    out[x] = static_cast<float>(fit);
    ++refined;
  }
  return refined;
}
}  // namespace

int RefineSubpixelZncc(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity_x16,
                       const StereoMatchParams& params, cv::Mat* disparity_px) {
  CV_Assert(left.type() == CV_8U && right.type() == CV_8U && disparity_x16.type() == CV_16S &&
            left.size() == right.size() && left.size() == disparity_x16.size());
  disparity_x16.convertTo(*disparity_px, CV_32F, 1.0 / 16.0);
  cv::max(*disparity_px, 0.0, *disparity_px);
  if (params.subpixel == StereoMatchParams::Subpixel::kSgbm) return 0;
  const int win = params.subpixel_window, r = win / 2;
  cv::Mat lf, rf, lsum, lsum2, rsum, rsum2;
  left.convertTo(lf, CV_32F);
  right.convertTo(rf, CV_32F);
  const cv::Size ks(win, win);
  cv::boxFilter(left, lsum, CV_32F, ks, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::sqrBoxFilter(left, lsum2, CV_32F, ks, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::boxFilter(right, rsum, CV_32F, ks, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::sqrBoxFilter(right, rsum2, CV_32F, ks, cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  std::vector<int> count(left.rows, 0);
  ParallelFor(left.rows, 0, [&](std::size_t i) {
    const int y = static_cast<int>(i);
    count[i] = RefineRow(y, lf, rf, lsum, lsum2, rsum, rsum2, disparity_x16.ptr<std::int16_t>(y), r,
                         params, disparity_px->ptr<float>(y));
  });
  int total = 0;
  for (int c : count) total += c;
  return total;
}

bool StereoMatchParams::IsValid(std::string* error) const {
  const auto bad = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (num_disparities < 0 || num_disparities % 16 != 0)
    return bad("num_disparities must be 0 (automatic) or a positive multiple of 16");
  if (block_size < 1 || block_size % 2 == 0) return bad("block_size must be odd and >= 1");
  if (p1 < 0 || p2 < 0 || (p2 <= p1 && !(p1 == 0 && p2 == 0)))
    return bad("p2 must be > p1 >= 0 (or both 0: OpenCV's recommendation)");
  if (uniqueness_ratio < 0) return bad("uniqueness_ratio must be >= 0");
  if (speckle_window_size < 0 || speckle_range < 0) return bad("speckle_* must be >= 0");
  if (pre_filter_cap < 1) return bad("pre_filter_cap must be >= 1");
  if (dots_at_1280x720 < 0) return bad("dots_at_1280x720 must be >= 0");
  if (!(dot_radius_px > 0)) return bad("dot_radius_px must be > 0");
  if (!(dot_intensity >= 0)) return bad("dot_intensity must be >= 0");
  if (!(ir_noise_sigma >= 0)) return bad("ir_noise_sigma must be >= 0");
  if (subpixel_window < 3 || subpixel_window > 15 || subpixel_window % 2 == 0)
    return bad("subpixel_window must be odd and in [3, 15]");
  if (!(subpixel_min_score >= -1 && subpixel_min_score <= 1))
    return bad("subpixel_min_score must be in [-1, 1]");
  return true;
}

StereoMatchParams ParseStereoMatchParams(const JsonCursor& c) {
  const JsonObject o(c, {"min_disparity", "num_disparities", "block_size", "p1", "p2",
                         "disp12_max_diff", "uniqueness_ratio", "speckle_window_size",
                         "speckle_range", "pre_filter_cap", "dots_at_1280x720", "dot_radius_px",
                         "dot_intensity", "ir_noise_sigma", "pattern_seed", "active", "mode",
                         "auto_min_disparity", "subpixel", "subpixel_window",
                         "subpixel_min_score"});
  StereoMatchParams p;
  sim_json::ReadInts(o, {{"min_disparity", &p.min_disparity},
                         {"num_disparities", &p.num_disparities},
                         {"block_size", &p.block_size},
                         {"p1", &p.p1},
                         {"p2", &p.p2},
                         {"disp12_max_diff", &p.disp12_max_diff},
                         {"uniqueness_ratio", &p.uniqueness_ratio},
                         {"speckle_window_size", &p.speckle_window_size},
                         {"speckle_range", &p.speckle_range},
                         {"pre_filter_cap", &p.pre_filter_cap},
                         {"dots_at_1280x720", &p.dots_at_1280x720},
                         {"subpixel_window", &p.subpixel_window}});
  sim_json::ReadNumbers(o, {{"dot_radius_px", &p.dot_radius_px},
                            {"dot_intensity", &p.dot_intensity},
                            {"ir_noise_sigma", &p.ir_noise_sigma},
                            {"subpixel_min_score", &p.subpixel_min_score}});
  sim_json::ReadUInt64(o, "pattern_seed", &p.pattern_seed);
  sim_json::ReadBool(o, "active", &p.active);
  sim_json::ReadBool(o, "auto_min_disparity", &p.auto_min_disparity);
  if (const auto m = o.Optional("mode")) {
    const std::string mode = m->String();
    if (mode == "sgbm") p.mode = StereoMatchParams::Mode::kSgbm;
    else if (mode == "hh") p.mode = StereoMatchParams::Mode::kHh;
    else if (mode == "sgbm_3way") p.mode = StereoMatchParams::Mode::kSgbm3Way;
    else if (mode == "hh4") p.mode = StereoMatchParams::Mode::kHh4;
    else m->Fail("must be sgbm, hh, sgbm_3way or hh4, got \"" + mode + "\"");
  }
  if (const auto m = o.Optional("subpixel")) {
    const std::string sp = m->String();
    if (sp == "sgbm") p.subpixel = StereoMatchParams::Subpixel::kSgbm;
    else if (sp == "zncc_parabola") p.subpixel = StereoMatchParams::Subpixel::kZnccParabola;
    else if (sp == "zncc_equiangular") p.subpixel = StereoMatchParams::Subpixel::kZnccEquiangular;
    else m->Fail("must be sgbm, zncc_parabola or zncc_equiangular, got \"" + sp + "\"");
  }
  std::string err;
  if (!p.IsValid(&err)) sim_json::FailInvalid(c, err);
  return p;
}

StereoMatchParams ParseStereoMatchParams(const std::string& text, const std::string& where) {
  const Json j = sim_json::ParseJsonObjectText(text, where);
  return ParseStereoMatchParams(JsonCursor{&j, where, ""});
}

StereoMatchResult RenderAndMatchStereo(const Renderer& renderer, const CameraSpec& left,
                                       double baseline_m, const StereoMatchParams& params,
                                       std::uint64_t seed, int frame_index) {
  std::string err;
  if (!params.IsValid(&err)) throw std::invalid_argument("RenderAndMatchStereo: " + err);
  if (!(baseline_m > 0)) throw std::invalid_argument("RenderAndMatchStereo: baseline must be > 0");
  const CameraIntrinsics& in = left.intrinsics;
  const int W = in.width, H = in.height;
  StereoMatchResult r;
  const auto t0 = std::chrono::steady_clock::now();
  CameraSpec right = left;
  right.name = left.name + "_right";
  right.world_from_cam = left.world_from_cam * Eigen::Translation3d(baseline_m, 0, 0);
  RenderOptions opt;
  opt.color = true;
  opt.depth = true;
  opt.ground_truth = false;
  // The IR images see every surface: the range gate is applied to the measured depth.
  CameraSpec left_all = left, right_all = right;
  left_all.min_depth_m = right_all.min_depth_m = 1e-4;
  left_all.max_depth_m = right_all.max_depth_m = 1e6;
  const Frame fl = renderer.Render(left_all, opt);
  const Frame fr = renderer.Render(right_all, opt);
  cv::Mat pattern, emitter_depth;
  if (params.active) {
    pattern = DotPattern(in, params);
    CameraSpec emitter = left_all;
    emitter.world_from_cam = left.world_from_cam * Eigen::Translation3d(0.5 * baseline_m, 0, 0);
    RenderOptions eo;
    eo.color = false;
    eo.ground_truth = false;
    emitter_depth = renderer.Render(emitter, eo).image.depth;
  }
  const std::uint64_t key = HashKey({seed, static_cast<std::uint64_t>(frame_index), 0x57E5u, kStreamIrNoise});
  r.left = IrImage(fl.image.color, fl.image.depth, in, params.active ? &pattern : nullptr,
                   &emitter_depth, 0.5 * baseline_m, params, HashKey({key, 0}));
  r.right = IrImage(fr.image.color, fr.image.depth, in, params.active ? &pattern : nullptr,
                    &emitter_depth, -0.5 * baseline_m, params, HashKey({key, 1}));
  const auto t1 = std::chrono::steady_clock::now();

  const double fb = in.fx * baseline_m;
  int min_disp = 0;
  const cv::Mat disp16 = MatchPair(r.left, r.right, left, fb, params, &min_disp);
  const auto t2 = std::chrono::steady_clock::now();
  cv::Mat disp_px;
  r.subpixel_refined = RefineSubpixelZncc(r.left, r.right, disp16, params, &disp_px);
  const auto t3 = std::chrono::steady_clock::now();

  r.disparity_measured = cv::Mat::zeros(H, W, CV_32F);
  r.depth_measured = cv::Mat::zeros(H, W, CV_32F);
  r.disparity_exact = cv::Mat::zeros(H, W, CV_32F);
  r.depth_exact = cv::Mat::zeros(H, W, CV_32F);
  r.invalid_reason = cv::Mat::zeros(H, W, CV_8U);
  const float zmin = static_cast<float>(left.min_depth_m), zmax = static_cast<float>(left.max_depth_m);
  for (int y = 0; y < H; ++y) {
    const std::int16_t* d = disp16.ptr<std::int16_t>(y);
    const float* dp = disp_px.ptr<float>(y);
    const float* ze = fl.image.depth.ptr<float>(y);
    float* dm = r.disparity_measured.ptr<float>(y);
    float* zm = r.depth_measured.ptr<float>(y);
    float* dx = r.disparity_exact.ptr<float>(y);
    float* zx = r.depth_exact.ptr<float>(y);
    std::uint8_t* reason = r.invalid_reason.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      const bool surface = ze[x] > 0;
      if (surface && ze[x] >= zmin && ze[x] <= zmax) {
        zx[x] = ze[x];
        dx[x] = static_cast<float>(fb / ze[x]);
      }
      const float disp = dp[x];
      if (d[x] > 0 && d[x] > (min_disp - 1) * 16) {
        const float z = static_cast<float>(fb / disp);
        if (z >= zmin && z <= zmax) {
          dm[x] = disp;
          zm[x] = z;
          reason[x] = kReasonValid;
          continue;
        }
        reason[x] = surface ? kReasonOutOfRange : kReasonNoSurface;
        continue;
      }
      reason[x] = surface ? kReasonStereoMismatch : kReasonNoSurface;
    }
  }
  r.render_ms = Ms(t0, t1);
  r.match_ms = Ms(t1, t2);
  r.subpixel_ms = params.subpixel == StereoMatchParams::Subpixel::kSgbm ? 0.0 : Ms(t2, t3);
  return r;
}

}  // namespace testbed
