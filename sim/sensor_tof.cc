// Time of flight (Azure Kinect / Kinect v2), SENSORS.md section 2.
//
// Per pixel: N x N sub-rays (a render at N x the resolution with scaled intrinsics, so
// sub-ray (i, j) of pixel (u, v) is hi-res pixel (N u + i, N v + j)); each sub-ray that
// hits a surface adds amplitude A_s = P rho cos(theta) / (r^2 N^2) (rho = linear luminance
// of the clean render, the albedo proxy [design]) at phase phi_s = 4 pi f r / c to four
// taps Q_k = B + sum_s A_s cos(phi_s + k pi / 2), B = ambient + sum_s A_s / contrast.
// Noise per tap: Poisson (normal approximation, variance Q_k; Q_k is thousands of
// electrons) + read noise; clipped to [0, full well]. phi = atan2(Q3 - Q1, Q0 - Q2),
// amplitude = |(Q0 - Q2, Q3 - Q1)| / 2; r = phi c / (4 pi f); z = r along the pixel-centre
// ray. Mixed pixels (sub-rays on a foreground and a background) get a phase between the
// two: flying pixels. Invalid: no sub-ray hit (kNoSurface), amplitude below threshold or
// a saturated tap (kDarkOrSpecular), outside the range (kOutOfRange), and with the edge
// filter a 3x3 depth spread above edge_max_delta_m + 6 sigma (sigma from
// the pixel's amplitude; kEdgeFilter).
// Multipath is not modelled [skipped].
#include <algorithm>
#include <cmath>

#include "sim/sensor_internal.h"

namespace testbed {
namespace sensor_internal {

void ApplyTimeOfFlight(const CaptureContext& ctx, SensorFrame& out) {
  const TofParams& tp = ctx.preset->tof;
  const SensorEffects& fx = ctx.preset->effects;
  const CameraSpec& cam = ctx.cam;
  const int W = cam.intrinsics.width, H = cam.intrinsics.height;
  const int N = fx.flying_pixels ? tp.supersample : 1;
  const int threads = ctx.options.threads;

  // The sub-ray render (the exact render itself when N = 1), range opened up: a ToF
  // camera measures whatever returns light; the range applies to the measured depth.
  CameraSpec hi = cam;
  hi.min_depth = 1e-4;
  hi.max_depth = 1e4;
  Frame hf;
  RayDirs hdirs;
  {
    hi.intrinsics.width = W * N;
    hi.intrinsics.height = H * N;
    hi.intrinsics.fx = cam.intrinsics.fx * N;
    hi.intrinsics.fy = cam.intrinsics.fy * N;
    hi.intrinsics.cx = (cam.intrinsics.cx + 0.5) * N - 0.5;
    hi.intrinsics.cy = (cam.intrinsics.cy + 0.5) * N - 0.5;
    RenderOptions ro;
    ro.color = true;
    ro.depth = true;
    ro.ground_truth = false;
    ro.normals = true;
    ro.threads = threads;
    // The lens table is not rebuilt at N x resolution: sub-rays are pinhole [limitation].
    hf = ctx.renderer->Render(hi, ro);
  }
  const cv::Mat& hz = hf.image.depth;
  const cv::Mat& hn = hf.gt.normals;
  const cv::Mat& hc = hf.image.color;

  const double c_light = 299792458.0;
  const double k_r = c_light / (4 * M_PI * tp.modulation_hz);  // metres per radian
  const double inv_n2 = 1.0 / (N * N);
  const std::uint64_t k_taps = ctx.Prefix(SensorStream::kTofTaps);

  cv::Mat depth(H, W, CV_32F, cv::Scalar(0));
  cv::Mat sigma(H, W, CV_32F, cv::Scalar(0));  // per-pixel noise estimate (m)
  cv::Mat& reason = out.invalid_reason;
  ForRows(threads, H, [&](int y) {
    auto* zr = depth.ptr<float>(y);
    auto* rr = reason.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      double signal[4] = {0, 0, 0, 0};
      double amp_sum = 0;
      bool any_hit = false;
      for (int j = 0; j < N; ++j) {
        const int sy = y * N + j;
        const float* zrow = hz.ptr<float>(sy);
        const cv::Vec3f* nrow = hn.ptr<cv::Vec3f>(sy);
        const std::uint8_t* crow = hc.ptr<std::uint8_t>(sy);
        for (int i = 0; i < N; ++i) {
          const int sx = x * N + i;
          const float z = zrow[sx];
          if (!(z > 0)) continue;
          any_hit = true;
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
          const double rho = LinearLuminance(crow + 3 * sx);
          const double a = tp.power * rho * cos_t / (r * r) * inv_n2;
          const double phi = r / k_r;  // 4 pi f r / c
          for (int k = 0; k < 4; ++k) signal[k] += a * std::cos(phi + k * M_PI / 2);
          amp_sum += a;
        }
      }
      if (!any_hit) {
        rr[x] = static_cast<std::uint8_t>(DepthInvalid::kNoSurface);
        continue;
      }
      const double B = tp.ambient_electrons + amp_sum / tp.contrast;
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
      if (saturated || amp < tp.amplitude_threshold) {
        rr[x] = static_cast<std::uint8_t>(DepthInvalid::kDarkOrSpecular);
        continue;
      }
      double phi = std::atan2(Q, I);
      if (phi < 0) phi += 2 * M_PI;
      const double r = phi * k_r;
      const Eigen::Vector3f d = ctx.dirs.Dir(cam, x, y);
      const double z = r / d.norm();
      if (!(z >= cam.min_depth && z <= cam.max_depth)) {
        rr[x] = static_cast<std::uint8_t>(DepthInvalid::kOutOfRange);
        continue;
      }
      rr[x] = 0;
      zr[x] = static_cast<float>(z);
      // sigma_phi = sqrt(2 (B + read^2)) / (2 A), B estimated as the mean tap.
      const double b_est = 0.25 * (q[0] + q[1] + q[2] + q[3]);
      const double rd2 = tp.read_noise_electrons * tp.read_noise_electrons;
      sigma.at<float>(y, x) =
          static_cast<float>(k_r * std::sqrt(2 * (b_est + rd2)) / (2 * amp) / d.norm());
    }
  });

  if (tp.edge_filter) {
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
    depth = filtered;
  }
  out.frame.image.depth = depth;
}

}  // namespace sensor_internal
}  // namespace testbed
