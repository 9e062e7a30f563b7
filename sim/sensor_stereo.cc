// Stereo (ZED, RealSense D435), SENSORS.md section 3.
//
// Cheap mode: z + N(0, sigma_z^2), sigma_z = z^2 sigma_d / (f b); disparity f b / z
// quantised to 1/8 px; z = f b / d. With `occlusion`, points the right camera (camera
// origin + b x) does not see (blocked segment, or outside its image) are kStereoMismatch.
// Faithful mode: sim/stereo_matching.h's RenderAndMatchStereo (render a pair and match).
// Exact disparity and depth are always written beside the measured ones.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sim/sensor_internal.h"
#include "sim/stereo_matching.h"

namespace testbed {
namespace sensor_internal {

void ApplyStereo(const CaptureContext& ctx, SensorFrame& out) {
  const SensorPreset& preset = *ctx.preset;
  const StereoParams& sp = preset.stereo;
  const CameraSpec& cam = ctx.cam;
  const int W = cam.intrinsics.width, H = cam.intrinsics.height;
  const double fb = cam.intrinsics.fx * sp.baseline_m;
  const int threads = ctx.options.threads;
  cv::Mat& reason = out.invalid_reason;
  const cv::Mat& z0 = out.depth_exact;

  if (preset.faithful) {
    const StereoMatchParams mp = preset.stereo_matching.value_or(StereoMatchParams{});
    StereoMatchResult r =
        RenderAndMatchStereo(*ctx.renderer, cam, sp.baseline_m, mp, ctx.seed, ctx.frame_index);
    out.frame.image.depth = r.depth_measured;
    out.disparity_measured = r.disparity_measured;
    out.disparity_exact = r.disparity_exact;
    out.right_color = r.right;
    // Keep the exact render's finer reasons (out of range) where the matcher says "no
    // surface"; otherwise the matcher's reasons.
    for (int y = 0; y < H; ++y) {
      for (int x = 0; x < W; ++x) {
        const std::uint8_t m = r.invalid_reason.at<std::uint8_t>(y, x);
        std::uint8_t& e = reason.at<std::uint8_t>(y, x);
        if (r.depth_measured.at<float>(y, x) > 0) {
          e = 0;
        } else if (e == 0 || m != static_cast<std::uint8_t>(DepthInvalid::kNoSurface)) {
          e = m == 0 ? static_cast<std::uint8_t>(DepthInvalid::kStereoMismatch) : m;
        }
      }
    }
    return;
  }

  if (sp.occlusion) {
    const cv::Mat pts = PointsFromDepth(cam, z0, ctx.dirs, ctx.options.threads);
    const cv::Mat occ =
        ctx.renderer->Occluded(cam, pts, Eigen::Vector3d(sp.baseline_m, 0, 0), threads);
    ForRows(threads, H, [&](int y) {
      const auto* p = pts.ptr<cv::Vec3f>(y);
      const auto* o = occ.ptr<std::uint8_t>(y);
      auto* r = reason.ptr<std::uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        if (r[x] != 0) continue;
        const double ur = cam.intrinsics.fx * (p[x][0] - sp.baseline_m) / p[x][2] +
                          cam.intrinsics.cx;
        if (o[x] || !(ur >= -0.5 && ur < W - 0.5)) {
          r[x] = static_cast<std::uint8_t>(DepthInvalid::kStereoMismatch);
        }
      }
    });
  }

  cv::Mat depth(H, W, CV_32F, cv::Scalar(0));
  cv::Mat disp(H, W, CV_32F, cv::Scalar(0)), disp_exact(H, W, CV_32F, cv::Scalar(0));
  const std::uint64_t k_noise = ctx.Prefix(SensorStream::kStereoNoise);
  const double step = sp.disparity_step_px;
  const bool quant = preset.effects.quantization && step > 0;
  ForRows(threads, H, [&](int y) {
    const float* zr = z0.ptr<float>(y);
    auto* r = reason.ptr<std::uint8_t>(y);
    auto* zo = depth.ptr<float>(y);
    auto* dm = disp.ptr<float>(y);
    auto* de = disp_exact.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      if (zr[x] > 0) de[x] = static_cast<float>(fb / zr[x]);
      if (r[x] != 0) continue;
      double z = zr[x];
      if (preset.effects.axial_noise) {
        const std::uint64_t pix = static_cast<std::uint64_t>(y) * W + x;
        z += z * z * sp.sigma_disparity_px / fb * NormalFromKey(CaptureContext::Key(k_noise, pix));
      }
      double d = z > 0 ? fb / z : 0.0;
      if (quant) d = std::round(d / step) * step;
      const double zm = d > 0 ? fb / d : 0.0;
      if (!(zm >= cam.min_depth_m && zm <= cam.max_depth_m)) {
        r[x] = static_cast<std::uint8_t>(DepthInvalid::kOutOfRange);
        continue;
      }
      zo[x] = static_cast<float>(zm);
      dm[x] = static_cast<float>(d);
    }
  });
  out.frame.image.depth = depth;
  out.disparity_measured = disp;
  out.disparity_exact = disp_exact;
}

}  // namespace sensor_internal
}  // namespace testbed
