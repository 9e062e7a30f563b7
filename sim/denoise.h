#pragma once
// Denoiser for low-sample photoreal renders: the edge-avoiding a-trous wavelet filter
// (Dammertz et al. 2010), guided by the primary hit's albedo, normal and distance and
// by the per-pixel luminance variance (as SVGF, Schied et al. 2017, uses it).
//
// The illumination (radiance / albedo) is filtered, then multiplied by the albedo again,
// so texture detail stays sharp. Each of `levels` passes is a 3 x 3 linear B-spline
// kernel with holes (step 2^level: five levels reach 31 px); a tap's weight is the
// kernel weight times
//   normal:    max(0, n_p . n_q)^sigma_normal
//   distance:  exp(-|z_p - z_q| / (sigma_depth * z_p * step))
//   albedo:    exp(-|a_p - a_q|^2 / sigma_albedo^2)
//   luminance: exp(-|l_p - l_q| / (sigma_luminance * sqrt(var_p) * 2^-level + eps))
// Pixels whose camera ray missed (distance 0) are neither filtered nor used.
// Rows run in parallel; each output pixel depends on its inputs only (any thread count
// gives the same bytes).
#include <vector>

#include "sim/path_tracer.h"

namespace testbed {

struct DenoiseParams {
  int levels = 5;
  float sigma_normal = 64.0f;
  float sigma_depth = 0.02f;     // relative distance difference per kernel step
  float sigma_albedo = 0.1f;
  float sigma_luminance = 4.0f;  // in standard deviations of the pixel's noise
};

// Returns the filtered linear radiance (3 floats per pixel, the layout of in.color).
std::vector<float> DenoiseATrous(const pt::Buffers& in, const DenoiseParams& params,
                                 int threads);

}  // namespace testbed
