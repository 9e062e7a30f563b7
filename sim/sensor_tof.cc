// Time of flight (Azure Kinect / Kinect v2), SENSORS.md section 2.
//
// Per pixel: N x N sub-rays (a render at N x the resolution with scaled intrinsics, so
// sub-ray (i, j) of pixel (u, v) is hi-res pixel (N u + i, N v + j)); each sub-ray that
// hits a surface adds amplitude A_s = P rho cos(theta) / (r^2 N^2) (rho = the surface's IR
// reflectance, FrameGroundTruth::ir_reflectance: the emitter lights the scene, so the
// return does not depend on the visible room light; ambient IR is ambient_electrons) at phase phi_s = 4 pi f r / c to four
// taps Q_k = B + sum_s A_s cos(phi_s + k pi / 2), B = ambient + sum_s A_s / contrast.
// Noise per tap: Poisson (normal approximation, variance Q_k; Q_k is thousands of
// electrons) + read noise; clipped to [0, full well]. phi = atan2(Q3 - Q1, Q0 - Q2),
// amplitude = |(Q0 - Q2, Q3 - Q1)| / 2; r = phi c / (4 pi f); z = r along the pixel-centre
// ray. Mixed pixels (sub-rays on a foreground and a background) get a phase between the
// two: flying pixels. Invalid: no sub-ray hit (kNoSurface), amplitude below threshold or
// a saturated tap (kDarkOrSpecular), outside the range (kOutOfRange), and with the edge
// filter a 3x3 depth spread above edge_max_delta_m + 6 sigma (sigma from
// the pixel's amplitude; kEdgeFilter), and with multipath on an ambiguous pixel (kMultipath).
//
// Multipath (optional, TofParams::multipath; SENSORS.md 2 "[design]: one bounce through K
// virtual point lights"), after instant radiosity (Keller 1997): the emitter sits at the
// camera centre, so the surfaces it lights directly are the ones the camera sees. The
// image is cut into G x G cells; each holds one VPL at a jittered pixel (stream
// kTofMultipath) standing for the cell's surface patch: its pixel-centre point p_j,
// normal n_j, albedo rho_j. With the direct model A = P rho cos / r^2 (camera gain
// included in P), the patch receives P Omega_cell (Omega_cell = cell pixels / (fx fy
// |dir_j|^3), the cell's solid angle) and, as a Lambertian reflector, delivers to the
// point x_i of pixel i the amplitude
//   A_ij = P rho_i rho_j Omega_cell cos_i cos_j / (pi max(d^2, area_j)) * V_ij
// at the phase of the path r_j + d + r_i (d = |x_i - p_j|, cos_i / cos_j the angles at
// either end, V_ij a shadow ray, area_j the patch area: the usual VPL clamp of the 1/d^2
// singularity). The indirect phasor sum_j A_ij e^(i phi_ij) adds to the taps and sum_j A_ij
// / contrast to their offset, before the tap noise. A pixel whose indirect phasor
// amplitude exceeds multipath_ambiguous_ratio x its direct amplitude is invalid
// (kMultipath, Azure Kinect's "ambiguous depth" [design threshold 0.3]). Indirect light is
// computed per pixel (its centre sub-ray), not per sub-ray: it varies slowly. Light that
// leaves the image (surfaces outside the field of view) is not counted [limitation].
// Near field (issue 18; NearFieldReturns): the 3^L x 3^L pixels around each pixel are
// gathered patch by patch instead of through the VPLs, whose clamp removed the corner's
// own light (the line of a right-angle corner receives rho / 2 of its direct light from
// the other wall, the form factor of a half-plane; the VPLs alone gave a few %). On the
// test corner: 1.10x the numerical integral on the line, 0.9-1.0x within 30 px of it,
// 0.7x at 100 px (VPL far field).
#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/sensor_internal.h"

namespace testbed {
namespace sensor_internal {
namespace {

// Pixel-centre samples of the output pixels (camera frame): point, normal turned towards
// the camera, IR reflectance (0 where no surface).
struct PixelSamples {
  cv::Mat pts, nrm, rho;
};

// Near field of the one-bounce model (file comment): pixel i gathers from the patches
// around it, where a concave corner's 1 / d^2 kernel puts its weight and the far-field
// VPLs (cells of W / G pixels, clamped at their area) miss it: ring 0 (i's pixel and its 8
// neighbours) from the N x N sub-rays; ring k = 1 .. L-1 the 3 x 3 grid of 3^k x 3^k pixel
// blocks around i less its centre block (= the rings inside), each block from 2 x 2
// samples at its quarters' centres (one midpoint underestimates the convex kernel by ~20 %
// on a corner). So the square of 3^L pixels around i is covered exactly once (the VPLs
// count only the part of their cell outside it). Each sample is the patch of its solid
// angle, as a VPL. No shadow ray [limitation: screen-space; exact for a concave corner].
// Adds to `acc` (re, im, amplitude sum).
void NearFieldReturns(const CaptureContext& ctx, const PixelSamples& ps, const PixelSamples& sub,
                      int N, double inv_2kr, cv::Mat& acc) {
  const TofParams& tp = ctx.preset->tof;
  const CameraIntrinsics& in = ctx.cam.intrinsics;
  const int W = in.width, H = in.height, L = tp.multipath_near_levels;
  ForRows(ctx.options.threads, H, [&](int y) {
    auto* a = acc.ptr<cv::Vec3d>(y);
    for (int x = 0; x < W; ++x) {
      const cv::Vec3f pi = ps.pts.ptr<cv::Vec3f>(y)[x];
      if (!(pi[2] > 0)) continue;
      const Eigen::Vector3d xi(pi[0], pi[1], pi[2]);
      const cv::Vec3f ni = ps.nrm.ptr<cv::Vec3f>(y)[x];
      const double ri = xi.norm(), rho_i = ps.rho.ptr<float>(y)[x];
      // One patch: the sample's point, normal, reflectance and solid angle (pixels^2 of
      // the output image).
      const auto add = [&](const PixelSamples& src, int u, int v, double pixels2) {
        const cv::Vec3f pj = src.pts.ptr<cv::Vec3f>(v)[u];
        if (!(pj[2] > 0)) return;
        const Eigen::Vector3d xj(pj[0], pj[1], pj[2]);
        const Eigen::Vector3d d = xj - xi;
        const double d2 = d.squaredNorm();
        if (!(d2 > 1e-12)) return;
        const double dist = std::sqrt(d2);
        const cv::Vec3f nj = src.nrm.ptr<cv::Vec3f>(v)[u];
        const double ci = (ni[0] * d.x() + ni[1] * d.y() + ni[2] * d.z()) / dist;
        const double cj = -(nj[0] * d.x() + nj[1] * d.y() + nj[2] * d.z()) / dist;
        if (!(ci > 0 && cj > 0)) return;
        const double rj = xj.norm(), dn = rj / pj[2];
        const double omega = pixels2 / (in.fx * in.fy * dn * dn * dn);
        const double cos_view = std::max(0.1, std::fabs(nj[0] * xj.x() + nj[1] * xj.y() + nj[2] * xj.z()) / rj);
        const double area = omega * rj * rj / cos_view;
        const double amp = tp.power * rho_i * src.rho.ptr<float>(v)[u] * omega / M_PI * ci * cj / std::max(d2, area);
        const double phase = (rj + dist + ri) * inv_2kr;
        a[x][0] += amp * std::cos(phase);
        a[x][1] += amp * std::sin(phase);
        a[x][2] += amp;
      };
      // Ring 0 (the pixel and its 8 neighbours) from the N x N sub-rays, where the kernel
      // is steepest; the pixel's own centre sub-ray is the receiver.
      const double sub2 = 1.0 / (static_cast<double>(N) * N);
      for (int v = std::max(0, y - 1) * N; v < std::min(H, y + 2) * N; ++v)
        for (int u = std::max(0, x - 1) * N; u < std::min(W, x + 2) * N; ++u)
          if (u != x * N + N / 2 || v != y * N + N / 2) add(sub, u, v, sub2);
      int s = 3;
      for (int k = 1; k < L; ++k, s *= 3) {
        for (int b = -1; b <= 1; ++b) {
          for (int c = -1; c <= 1; ++c) {
            if (b == 0 && c == 0) continue;
            // 2 x 2 samples a block (its quarters' centres): a block's midpoint alone
            // underestimates the convex 1 / d^2 kernel over it.
            const int q = s / 4 + 1;
            for (int qb : {-q, q})
              for (int qc : {-q, q}) {
                const int u = x + c * s + qc, v = y + b * s + qb;
                if (u < 0 || v < 0 || u >= W || v >= H) continue;
                add(ps, u, v, 0.25 * s * s);
              }
          }
        }
      }
    }
  });
}

// Fraction of the image cell [x0, x1) x [y0, y1) outside the near-field square of pixel
// (x, y) (side 3^L, centred on the pixel): the share of a VPL that the near field does not
// already count.
double OutsideNearField(double x0, double x1, double y0, double y1, int x, int y, double half) {
  const double ox = std::max(0.0, std::min(x1, x + 0.5 + half) - std::max(x0, x + 0.5 - half));
  const double oy = std::max(0.0, std::min(y1, y + 0.5 + half) - std::max(y0, y + 0.5 - half));
  return 1.0 - ox * oy / ((x1 - x0) * (y1 - y0));
}

// Samples of the sub-ray render `hf` (camera `hi`, N x N sub-rays a pixel): point (camera
// frame), normal turned towards the camera, IR reflectance; `centres`: one per output
// pixel (its centre sub-ray), else every sub-ray.
PixelSamples SamplesOf(const CameraSpec& hi, const Frame& hf, int N, bool centres, int threads) {
  const cv::Mat& hz = hf.image.depth;
  const cv::Mat& hn = hf.gt.normals;
  const cv::Mat& hc = hf.gt.ir_reflectance;
  const CameraIntrinsics& hin = hi.intrinsics;
  const int step = centres ? N : 1, off = centres ? N / 2 : 0;
  const int W = hz.cols / step, H = hz.rows / step;
  PixelSamples ps;
  ps.pts.create(H, W, CV_32FC3);
  ps.nrm.create(H, W, CV_32FC3);
  ps.rho.create(H, W, CV_32F);
  ForRows(threads, H, [&](int y) {
    const int sy = y * step + off;
    for (int x = 0; x < W; ++x) {
      const int sx = x * step + off;
      const float z = hz.ptr<float>(sy)[sx];
      const Eigen::Vector3f d((static_cast<float>(sx) - static_cast<float>(hin.cx)) / static_cast<float>(hin.fx),
                              (static_cast<float>(sy) - static_cast<float>(hin.cy)) / static_cast<float>(hin.fy), 1.0f);
      cv::Vec3f n = hn.ptr<cv::Vec3f>(sy)[sx];
      if (n[0] * d.x() + n[1] * d.y() + n[2] * d.z() > 0) n = -n;
      ps.pts.ptr<cv::Vec3f>(y)[x] = z > 0 ? cv::Vec3f(z * d.x(), z * d.y(), z) : cv::Vec3f(0, 0, 0);
      ps.nrm.ptr<cv::Vec3f>(y)[x] = n;
      ps.rho.ptr<float>(y)[x] = z > 0 ? hc.ptr<float>(sy)[sx] : 0.f;
    }
  });
  return ps;
}

// Per output pixel: the indirect phasor (re, im) and amplitude sum (CV_64FC3) of the
// one-bounce multipath model above. `hi` / `hf`: the N x N sub-ray camera and render.
cv::Mat IndirectReturns(const CaptureContext& ctx, const CameraSpec& hi, const Frame& hf,
                        int N, double k_r) {
  const TofParams& tp = ctx.preset->tof;
  const CameraIntrinsics& in = ctx.cam.intrinsics;
  const int W = in.width, H = in.height;
  const int threads = ctx.options.threads;
  // Pixel-centre sample of every output pixel; the sub-rays too (the near field's ring 0).
  PixelSamples ps = SamplesOf(hi, hf, N, true, threads);
  const cv::Mat& pts = ps.pts;
  const cv::Mat& nrm = ps.nrm;
  const cv::Mat& rho = ps.rho;
  PixelSamples sub;
  if (tp.multipath_near_levels > 0) sub = SamplesOf(hi, hf, N, false, threads);
  struct Vpl {
    Eigen::Vector3d p, n;
    double r = 0, weight = 0, area = 0;  // weight = rho_j Omega_cell / pi
    double x0 = 0, x1 = 0, y0 = 0, y1 = 0;  // its image cell (pixel edges)
  };
  const int G = tp.multipath_grid;
  const double cell_pixels = static_cast<double>(W) * H / (static_cast<double>(G) * G);
  const KeyStream ks(ctx.Prefix(SensorStream::kTofMultipath));
  std::vector<Vpl> vpls;
  for (int gy = 0; gy < G; ++gy) {
    for (int gx = 0; gx < G; ++gx) {
      const std::uint64_t cell = static_cast<std::uint64_t>(gy) * G + gx;
      const int u = std::min(W - 1, static_cast<int>((gx + KeyUniform(ks.Key(cell, 0))) * W / G));
      const int v = std::min(H - 1, static_cast<int>((gy + KeyUniform(ks.Key(cell, 1))) * H / G));
      const cv::Vec3f p = pts.at<cv::Vec3f>(v, u);
      if (!(p[2] > 0)) continue;
      Vpl l;
      l.x0 = gx * static_cast<double>(W) / G - 0.5;
      l.x1 = (gx + 1) * static_cast<double>(W) / G - 0.5;
      l.y0 = gy * static_cast<double>(H) / G - 0.5;
      l.y1 = (gy + 1) * static_cast<double>(H) / G - 0.5;
      l.p = Eigen::Vector3d(p[0], p[1], p[2]);
      const cv::Vec3f n = nrm.at<cv::Vec3f>(v, u);
      l.n = Eigen::Vector3d(n[0], n[1], n[2]);
      l.r = l.p.norm();
      const double dir_norm = l.r / p[2];  // |(x, y, 1)| of the pixel's ray
      const double omega = cell_pixels / (in.fx * in.fy * dir_norm * dir_norm * dir_norm);
      l.weight = rho.at<float>(v, u) * omega / M_PI;
      const double cos_view = std::max(0.1, std::fabs(l.n.dot(l.p)) / l.r);
      l.area = omega * l.r * l.r / cos_view;
      vpls.push_back(l);
    }
  }
  cv::Mat acc(H, W, CV_64FC3, cv::Scalar(0, 0, 0));
  const double inv_2kr = 1.0 / (2.0 * k_r);  // phase per metre of path: 2 pi f / c
  double near_half = 0;  // half the side of the near-field square (px)
  if (tp.multipath_near_levels > 0) {
    NearFieldReturns(ctx, ps, sub, N, inv_2kr, acc);
    near_half = 0.5 * std::pow(3.0, tp.multipath_near_levels);
  }
  for (const Vpl& l : vpls) {  // VPLs in a fixed order: sums independent of threads
    cv::Mat occ;
    if (tp.multipath_visibility) occ = ctx.renderer->Occluded(ctx.cam, pts, l.p, threads);
    ForRows(threads, H, [&](int y) {
      const auto* pr = pts.ptr<cv::Vec3f>(y);
      const auto* nr = nrm.ptr<cv::Vec3f>(y);
      const float* rr = rho.ptr<float>(y);
      const std::uint8_t* o = occ.empty() ? nullptr : occ.ptr<std::uint8_t>(y);
      auto* a = acc.ptr<cv::Vec3d>(y);
      for (int x = 0; x < W; ++x) {
        if (!(pr[x][2] > 0) || (o && o[x])) continue;
        const Eigen::Vector3d xi(pr[x][0], pr[x][1], pr[x][2]);
        const Eigen::Vector3d d = l.p - xi;
        const double d2 = d.squaredNorm();
        if (!(d2 > 1e-12)) continue;
        const double dist = std::sqrt(d2);
        const double ci = (nr[x][0] * d.x() + nr[x][1] * d.y() + nr[x][2] * d.z()) / dist;
        const double cj = -l.n.dot(d) / dist;
        if (!(ci > 0 && cj > 0)) continue;
        const double far = near_half > 0 ? OutsideNearField(l.x0, l.x1, l.y0, l.y1, x, y, near_half) : 1.0;
        if (!(far > 0)) continue;
        const double amp = far * tp.power * rr[x] * l.weight * ci * cj / std::max(d2, l.area);
        const double phase = (l.r + dist + xi.norm()) * inv_2kr;
        a[x][0] += amp * std::cos(phase);
        a[x][1] += amp * std::sin(phase);
        a[x][2] += amp;
      }
    });
  }
  return acc;
}

// The sub-ray render (the exact render itself when N = 1), range opened up: a ToF
// camera measures whatever returns light; the range applies to the measured depth.
Frame RenderSubRays(const CaptureContext& ctx, int N, CameraSpec* hi) {
  const CameraSpec& cam = ctx.cam;
  *hi = cam;
  hi->min_depth_m = 1e-4;
  hi->max_depth_m = 1e4;
  hi->intrinsics.width = cam.intrinsics.width * N;
  hi->intrinsics.height = cam.intrinsics.height * N;
  hi->intrinsics.fx = cam.intrinsics.fx * N;
  hi->intrinsics.fy = cam.intrinsics.fy * N;
  hi->intrinsics.cx = (cam.intrinsics.cx + 0.5) * N - 0.5;
  hi->intrinsics.cy = (cam.intrinsics.cy + 0.5) * N - 0.5;
  RenderOptions ro;
  ro.color = false;  // the return is the IR reflectance, not the visible shading
  ro.ir_reflectance = true;
  ro.depth = true;
  ro.ground_truth = false;
  ro.normals = true;
  ro.threads = ctx.options.threads;
  // The lens table is not rebuilt at N x resolution: sub-rays are pinhole [limitation].
  return ctx.renderer->Render(*hi, ro);
}

// The noise-free taps of one pixel: sum over its N x N sub-rays.
struct PixelSignal {
  double signal[4] = {0, 0, 0, 0};
  double amp_sum = 0;
  bool any_hit = false;
};

// The ToF model of one capture over the sub-ray render (file comment).
struct TofModel {
  const CaptureContext& ctx;
  const TofParams& tp;
  const SensorEffects& fx;
  const CameraSpec& hi;
  const Frame& hf;
  int N;
  double k_r;  // metres per radian
  double inv_n2;
  std::uint64_t k_taps;
  const cv::Mat& indirect;  // CV_64FC3 or empty

  PixelSignal SumSubRays(int x, int y) const {
    PixelSignal s;
    const cv::Mat& hz = hf.image.depth;
    const cv::Mat& hn = hf.gt.normals;
    const cv::Mat& hc = hf.gt.ir_reflectance;
    for (int j = 0; j < N; ++j) {
      const int sy = y * N + j;
      const float* zrow = hz.ptr<float>(sy);
      const cv::Vec3f* nrow = hn.ptr<cv::Vec3f>(sy);
      const float* crow = hc.ptr<float>(sy);
      for (int i = 0; i < N; ++i) {
        const int sx = x * N + i;
        const float z = zrow[sx];
        if (!(z > 0)) continue;
        s.any_hit = true;
        const Eigen::Vector3f d(
            (static_cast<float>(sx) - static_cast<float>(hi.intrinsics.cx)) /
                static_cast<float>(hi.intrinsics.fx),
            (static_cast<float>(sy) - static_cast<float>(hi.intrinsics.cy)) /
                static_cast<float>(hi.intrinsics.fy),
            1.0f);
        const double dn = d.norm();
        const double r = z * dn;
        const double cos_t = std::fabs(nrow[sx][0] * d.x() + nrow[sx][1] * d.y() +
                                       nrow[sx][2] * d.z()) / dn;
        const double rho = crow[sx];
        const double a = tp.power * rho * cos_t / (r * r) * inv_n2;
        const double phi = r / k_r;  // 4 pi f r / c
        for (int k = 0; k < 4; ++k) s.signal[k] += a * std::cos(phi + k * M_PI / 2);
        s.amp_sum += a;
      }
    }
    return s;
  }

  // Pixel (x, y): its reason, and where valid its depth *z and noise estimate *sigma.
  // *ratio_out (multipath on): indirect / direct amplitude of the noise-free signal.
  DepthInvalid Measure(int x, int y, int W, float* z_out, float* sigma_out, float* ratio_out) const {
    PixelSignal s = SumSubRays(x, y);
    if (!s.any_hit) return DepthInvalid::kNoSurface;
    double* signal = s.signal;
    const double direct_amp = std::hypot(signal[0], signal[3]);
    double indirect_amp = 0;
    if (!indirect.empty()) {
      const cv::Vec3d& ind = indirect.at<cv::Vec3d>(y, x);
      // sum A cos(phi + k pi / 2) = Re, -Im, -Re, Im of the phasor.
      signal[0] += ind[0];
      signal[1] -= ind[1];
      signal[2] -= ind[0];
      signal[3] += ind[1];
      s.amp_sum += ind[2];
      indirect_amp = std::hypot(ind[0], ind[1]);
      *ratio_out = static_cast<float>(direct_amp > 0 ? indirect_amp / direct_amp : 0.0);
    }
    const double B = tp.ambient_electrons + s.amp_sum / tp.contrast;
    double q[4];
    bool saturated = false;
    const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
    for (int k = 0; k < 4; ++k) {
      double v = B + signal[k];
      if (fx.tof_noise) {
        const double var = std::max(0.0, v) +
                           tp.read_noise_electrons * tp.read_noise_electrons;
        v += std::sqrt(var) * NormalFromKey(CaptureContext::Key(k_taps, pix, k));
      }
      if (v >= tp.full_well_electrons) {
        v = tp.full_well_electrons;
        saturated = true;
      }
      q[k] = std::max(0.0, v);
    }
    const double I = q[0] - q[2], Q = q[3] - q[1];
    const double amp = 0.5 * std::sqrt(I * I + Q * Q);
    if (saturated || amp < tp.amplitude_threshold) return DepthInvalid::kDarkOrSpecular;
    if (!indirect.empty() && indirect_amp > tp.multipath_ambiguous_ratio * direct_amp) {
      return DepthInvalid::kMultipath;
    }
    double phi = std::atan2(Q, I);
    if (phi < 0) phi += 2 * M_PI;
    const double r = phi * k_r;
    const Eigen::Vector3f d = ctx.dirs.Dir(ctx.cam, x, y);
    const double z = r / d.norm();
    if (!(z >= ctx.cam.min_depth_m && z <= ctx.cam.max_depth_m)) return DepthInvalid::kOutOfRange;
    *z_out = static_cast<float>(z);
    // sigma_phi = sqrt(2 (B + read^2)) / (2 A), B estimated as the mean tap.
    const double b_est = 0.25 * (q[0] + q[1] + q[2] + q[3]);
    const double rd2 = tp.read_noise_electrons * tp.read_noise_electrons;
    *sigma_out = static_cast<float>(k_r * std::sqrt(2 * (b_est + rd2)) / (2 * amp) / d.norm());
    return DepthInvalid::kValid;
  }
};

// Flying pixel filter: invalid (kEdgeFilter) where the 3x3 depth spread exceeds
// edge_max_delta_m + edge_noise_sigmas * sigma.
cv::Mat EdgeFilter(const TofParams& tp, const cv::Mat& depth, const cv::Mat& sigma,
                   int threads, cv::Mat& reason) {
  const int W = depth.cols, H = depth.rows;
  cv::Mat filtered = depth.clone();
  ForRows(threads, H, [&](int y) {
    for (int x = 0; x < W; ++x) {
      const float z = depth.at<float>(y, x);
      if (!(z > 0)) continue;
      float lo = z, hi_z = z;
      for (int j = std::max(0, y - 1); j <= std::min(H - 1, y + 1); ++j) {
        for (int i = std::max(0, x - 1); i <= std::min(W - 1, x + 1); ++i) {
          const float v = depth.at<float>(j, i);
          if (!(v > 0)) continue;
          lo = std::min(lo, v);
          hi_z = std::max(hi_z, v);
        }
      }
      if (hi_z - lo > tp.edge_max_delta_m + tp.edge_noise_sigmas * sigma.at<float>(y, x)) {
        filtered.at<float>(y, x) = 0;
        reason.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(DepthInvalid::kEdgeFilter);
      }
    }
  });
  return filtered;
}

}  // namespace

void ApplyTimeOfFlight(const CaptureContext& ctx, SensorFrame& out) {
  const TofParams& tp = ctx.preset->tof;
  const SensorEffects& fx = ctx.preset->effects;
  const int W = ctx.cam.intrinsics.width, H = ctx.cam.intrinsics.height;
  const int N = fx.flying_pixels ? tp.supersample : 1;
  const int threads = ctx.options.threads;
  CameraSpec hi;
  const Frame hf = RenderSubRays(ctx, N, &hi);
  const double c_light = 299792458.0;
  const double k_r = c_light / (4 * M_PI * tp.modulation_hz);  // metres per radian
  // Multipath: per-pixel indirect phasor (re, im) and amplitude sum, CV_64FC3.
  cv::Mat indirect;
  if (tp.multipath) indirect = IndirectReturns(ctx, hi, hf, N, k_r);
  const TofModel model{ctx, tp, fx, hi, hf, N, k_r, 1.0 / (N * N),
                       ctx.Prefix(SensorStream::kTofTaps), indirect};

  cv::Mat depth(H, W, CV_32F, cv::Scalar(0));
  cv::Mat sigma(H, W, CV_32F, cv::Scalar(0));  // per-pixel noise estimate (m)
  cv::Mat& reason = out.invalid_reason;
  cv::Mat ratio(H, W, CV_32F, cv::Scalar(0));
  ForRows(threads, H, [&](int y) {
    auto* zr = depth.ptr<float>(y);
    auto* sr = sigma.ptr<float>(y);
    auto* rr = reason.ptr<std::uint8_t>(y);
    auto* mr = ratio.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      rr[x] = static_cast<std::uint8_t>(model.Measure(x, y, W, &zr[x], &sr[x], &mr[x]));
    }
  });
  if (tp.multipath) out.multipath_ratio = ratio;
  if (tp.edge_filter) depth = EdgeFilter(tp, depth, sigma, threads, reason);
  out.frame.image.depth = depth;
}

}  // namespace sensor_internal
}  // namespace testbed
