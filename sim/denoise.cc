// The edge-avoiding a-trous denoiser (sim/denoise.h).
#include "sim/denoise.h"

#include <algorithm>
#include <cmath>

#include "core/parallel.h"

namespace testbed {
namespace {

constexpr float kEps = 1e-4f;
// 3 x 3 linear B-spline taps per level (the 5 x 5 B3 kernel costs 2.8 x as much for a
// similar result once five levels reach 31 px; the 640 x 480 frame budget decides).
constexpr float kKernel[3] = {0.25f, 0.5f, 0.25f};

inline float Lum(const float* c) { return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2]; }

// x^64 style power for integer-ish exponents: repeated squaring when sigma is a power of
// two, std::pow otherwise.
inline float NormalWeight(float d, float sigma) {
  if (d <= 0) return 0.0f;
  if (sigma == 64.0f) {
    for (int i = 0; i < 6; ++i) d *= d;
    return d;
  }
  return std::pow(d, sigma);
}

struct Guides {
  const pt::Buffers& in;
  std::vector<float> sigma_l;  // per pixel: sigma_luminance * noise std of illumination
};

// One a-trous pass with hole size `step` from `src` to `dst` (illumination, 3 per px).
void Pass(const Guides& g, const DenoiseParams& p, int step, float level_scale,
          const std::vector<float>& src, std::vector<float>* dst, int threads) {
  const pt::Buffers& in = g.in;
  const int W = in.width, H = in.height;
  const float inv_sa2 = 1.0f / (p.sigma_albedo * p.sigma_albedo);
  ParallelFor(static_cast<std::size_t>(H), threads, [&](std::size_t row) {
    const int y = static_cast<int>(row);
    for (int x = 0; x < W; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      const float zp = in.depth[i];
      if (zp <= 0) {
        for (int c = 0; c < 3; ++c) (*dst)[3 * i + c] = src[3 * i + c];
        continue;
      }
      const float* np = &in.normal[3 * i];
      const float* ap = &in.albedo[3 * i];
      const float lp = Lum(&src[3 * i]);
      const float inv_z = 1.0f / (p.sigma_depth * zp * static_cast<float>(step));
      const float inv_l = 1.0f / (g.sigma_l[i] * level_scale + kEps);
      float sum[3] = {0, 0, 0}, wsum = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        const int qy = y + dy * step;
        if (qy < 0 || qy >= H) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = x + dx * step;
          if (qx < 0 || qx >= W) continue;
          const std::size_t j = static_cast<std::size_t>(qy) * W + qx;
          const float zq = in.depth[j];
          if (zq <= 0) continue;
          const float* nq = &in.normal[3 * j];
          const float wn = NormalWeight(np[0] * nq[0] + np[1] * nq[1] + np[2] * nq[2],
                                        p.sigma_normal);
          if (wn <= 0) continue;
          const float* aq = &in.albedo[3 * j];
          const float da = (ap[0] - aq[0]) * (ap[0] - aq[0]) + (ap[1] - aq[1]) * (ap[1] - aq[1]) +
                           (ap[2] - aq[2]) * (ap[2] - aq[2]);
          const float e = std::abs(zp - zq) * inv_z + da * inv_sa2 +
                          std::abs(lp - Lum(&src[3 * j])) * inv_l;
          const float w = kKernel[dx + 1] * kKernel[dy + 1] * wn * std::exp(-e);
          for (int c = 0; c < 3; ++c) sum[c] += w * src[3 * j + c];
          wsum += w;
        }
      }
      for (int c = 0; c < 3; ++c) {
        (*dst)[3 * i + c] = wsum > 0 ? sum[c] / wsum : src[3 * i + c];
      }
    }
  });
}

}  // namespace

std::vector<float> DenoiseATrous(const pt::Buffers& in, const DenoiseParams& params,
                                 int threads) {
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  Guides g{in, std::vector<float>(n, 0.0f)};
  std::vector<float> illum(3 * n), next(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    float a_lum = 0;
    for (int c = 0; c < 3; ++c) {
      const float a = in.albedo[3 * i + c];
      illum[3 * i + c] = in.depth[i] > 0 ? in.color[3 * i + c] / (a + kEps) : in.color[3 * i + c];
      a_lum += (c == 0 ? 0.2126f : c == 1 ? 0.7152f : 0.0722f) * (a + kEps);
    }
    g.sigma_l[i] = a_lum;  // for now; the noise std below
  }
  // The noise std of the illumination from the variance averaged over 5 x 5 pixels (a
  // 4-sample variance alone is too noisy to steer the filter).
  const int W = in.width, H = in.height;
  ParallelFor(static_cast<std::size_t>(H), threads, [&](std::size_t row) {
    const int y = static_cast<int>(row);
    for (int x = 0; x < W; ++x) {
      double v = 0;
      int k = 0;
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
          v += in.variance[static_cast<std::size_t>(qy) * W + qx];
          ++k;
        }
      }
      const std::size_t i = static_cast<std::size_t>(y) * W + x;
      g.sigma_l[i] = params.sigma_luminance * static_cast<float>(std::sqrt(v / k)) / g.sigma_l[i];
    }
  });
  for (int level = 0; level < params.levels; ++level) {
    Pass(g, params, 1 << level, std::ldexp(1.0f, -level), illum, &next, threads);
    illum.swap(next);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (in.depth[i] <= 0) continue;
    for (int c = 0; c < 3; ++c) illum[3 * i + c] *= in.albedo[3 * i + c] + kEps;
  }
  return illum;
}

}  // namespace testbed
