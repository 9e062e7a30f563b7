// Colour camera image formation (sim/color_camera.h, SENSORS.md section 4).
#include "sim/color_camera.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "core/random.h"
#include "sim/sensor_random.h"
#include "sim/sim_json.h"

namespace testbed {
namespace {

using sensor_internal::KeyStream;
using sensor_internal::KeyUniform;
using sensor_internal::ZigguratNormal;

// body(y) for every row, rows in parallel blocks (OpenCV's pool); every row is written by
// one call, so the result does not depend on the thread count.
template <typename Body>
void ParallelRows(int rows, const Body& body) {
  cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) body(y);
  });
}

// Effect streams of this module (inside the caller's sensor id).
constexpr std::uint64_t kStreamLevels = 0xC01;   // per-frame lambda_s / lambda_r
constexpr std::uint64_t kStreamShot = 0xC02;     // Poisson
constexpr std::uint64_t kStreamRead = 0xC03;     // Gaussian read noise
constexpr std::uint64_t kStreamGaussian = 0xC04; // cheap mode
constexpr std::uint64_t kStreamMotion = 0xC05;   // per-frame offset of the sub-frame times

// Poisson(mean) from one keyed uniform: CDF inversion below 64, normal approximation
// (rounded, >= 0) above.
double PoissonFromKey(double mean, std::uint64_t key) {
  if (!(mean > 0)) return 0.0;
  if (mean >= 64.0) {
    const double n = std::round(mean + std::sqrt(mean) * ZigguratNormal(key));
    return std::max(0.0, n);
  }
  const double u = KeyUniform(key);
  double p = std::exp(-mean), cdf = p;
  int k = 0;
  while (u > cdf && k < 1000) {
    ++k;
    p *= mean / k;
    cdf += p;
  }
  return static_cast<double>(k);
}

std::uint64_t FrameKey(std::uint64_t seed, int frame_index, std::uint64_t sensor_id,
                       std::uint64_t stream) {
  return HashKey({seed, static_cast<std::uint64_t>(frame_index), sensor_id, stream});
}

cv::Mat DiskKernel(int radius) {
  cv::Mat k = cv::Mat::zeros(2 * radius + 1, 2 * radius + 1, CV_32F);
  cv::circle(k, {radius, radius}, radius, cv::Scalar(1.0), cv::FILLED, cv::LINE_8);
  k /= cv::sum(k)[0];
  return k;
}

// Thin-lens defocus: circle-of-confusion diameter (px) per pixel, blur levels 0..kMax
// and per-pixel linear blend between the two nearest levels (a gather: deterministic).
cv::Mat Defocus(const cv::Mat& lin, const cv::Mat& depth, const ColorCameraParams& p) {
  constexpr int kMaxRadius = 8;
  const double f = p.focal_length_mm, zf = p.focus_distance_m * 1000.0;
  const double aperture = f / p.f_number;
  cv::Mat radius(lin.size(), CV_32F);
  ParallelRows(lin.rows, [&](int y) {
    const float* d = depth.ptr<float>(y);
    float* r = radius.ptr<float>(y);
    for (int x = 0; x < lin.cols; ++x) {
      const double z = d[x] > 0 ? d[x] * 1000.0 : 1e9;  // background: far
      const double coc_mm = aperture * std::abs(z - zf) / z * f / std::max(1e-6, zf - f);
      const double px = coc_mm * 1000.0 / p.pixel_pitch_um;
      r[x] = static_cast<float>(std::min<double>(kMaxRadius, 0.5 * px));
    }
  });
  double rmax = 0;
  cv::minMaxLoc(radius, nullptr, &rmax);
  const int levels = static_cast<int>(std::ceil(rmax));
  if (levels == 0) return lin;
  std::vector<cv::Mat> blurred(levels + 1);
  blurred[0] = lin;
  for (int l = 1; l <= levels; ++l) {
    cv::filter2D(lin, blurred[l], -1, DiskKernel(l), {-1, -1}, 0, cv::BORDER_REFLECT);
  }
  cv::Mat out(lin.size(), lin.type());
  ParallelRows(lin.rows, [&](int y) {
    const float* r = radius.ptr<float>(y);
    auto* o = out.ptr<cv::Vec3f>(y);
    for (int x = 0; x < lin.cols; ++x) {
      const int l0 = static_cast<int>(std::floor(r[x]));
      const int l1 = std::min(levels, l0 + 1);
      const float a = r[x] - static_cast<float>(l0);
      o[x] = (1.f - a) * blurred[l0].at<cv::Vec3f>(y, x) + a * blurred[l1].at<cv::Vec3f>(y, x);
    }
  });
  return out;
}

// Cheap mode: N(0, sigma^2) per (pixel, channel) idx = y 3W + 3x + c, key
// HashKey({stream key, idx}) (a KeyStream), normal by the ziggurat (sim/sensor_random.h).
cv::Mat GaussianNoise(const cv::Mat& clean_bgr, const ColorCameraParams& p, std::uint64_t key,
                      cv::Mat* dst) {
  const int W = clean_bgr.cols, H = clean_bgr.rows;
  const KeyStream ks(key);
  const double s255 = 255.0 * p.gaussian_sigma;
  cv::Mat out;
  if (dst) {
    dst->create(H, W, CV_8UC3);  // no-op when dst is clean_bgr
    out = *dst;
  } else {
    out.create(H, W, CV_8UC3);
  }
  ParallelRows(H, [&](int y) {
    const auto* in = clean_bgr.ptr<std::uint8_t>(y);
    auto* o = out.ptr<std::uint8_t>(y);
    const std::uint64_t base = static_cast<std::uint64_t>(y) * 3 * W;
    for (int i = 0; i < 3 * W; ++i) {
      const double v = in[i] + s255 * ZigguratNormal(ks.Pixel(base + i));
      o[i] = static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0) + 0.5);  // round, v >= 0
    }
  });
  return out;
}

// BGR bytes -> linear RGB float (x^gamma).
cv::Mat ToLinearRgb(const cv::Mat& clean_bgr, double gamma) {
  cv::Mat lin(clean_bgr.rows, clean_bgr.cols, CV_32FC3);
  float lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(std::pow(i / 255.0, gamma));
  ParallelRows(clean_bgr.rows, [&](int y) {
    const auto* in = clean_bgr.ptr<cv::Vec3b>(y);
    auto* o = lin.ptr<cv::Vec3f>(y);
    for (int x = 0; x < clean_bgr.cols; ++x) o[x] = {lut[in[x][2]], lut[in[x][1]], lut[in[x][0]]};  // RGB
  });
  return lin;
}

// cos^4 falloff of the off-axis angle, blended by p.vignetting.
void Vignette(cv::Mat& lin, const ColorCameraParams& p) {
  const int W = lin.cols, H = lin.rows;
  const double f = p.vignetting_fx > 0 ? p.vignetting_fx : W;
  const double cx = 0.5 * (W - 1), cy = 0.5 * (H - 1);
  ParallelRows(H, [&](int y) {
    auto* o = lin.ptr<cv::Vec3f>(y);
    for (int x = 0; x < W; ++x) {
      const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
      const double c2 = f * f / (f * f + r2);
      const double g = 1.0 - p.vignetting * (1.0 - c2 * c2);
      o[x] *= static_cast<float>(g);
    }
  });
}

// Unprocess (Brooks et al.): inverse colour matrix and inverse white balance, so that the
// forward ISP gives back the clean colours when there is no noise; RGGB mosaic of the
// camera-raw values.
cv::Mat MosaicRaw(const cv::Mat& lin, const ColorCameraParams& p, const cv::Matx33d& ccm_inv) {
  const int W = lin.cols, H = lin.rows;
  cv::Mat raw(H, W, CV_32F);
  ParallelRows(H, [&](int y) {
    const auto* in = lin.ptr<cv::Vec3f>(y);
    float* r = raw.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const cv::Vec3d rgb(in[x][0], in[x][1], in[x][2]);
      const cv::Vec3d cam = ccm_inv * rgb;
      const int ch = (y & 1) == 0 ? ((x & 1) == 0 ? 0 : 1) : ((x & 1) == 0 ? 1 : 2);
      r[x] = static_cast<float>(cam[ch] / p.wb_gains[ch]);
    }
  });
  return raw;
}

// Clip to [0, 1] and quantise to `levels` (2^bit_depth - 1), 16 bit.
cv::Mat QuantiseRaw(const cv::Mat& raw, double levels) {
  cv::Mat raw16(raw.rows, raw.cols, CV_16U);
  ParallelRows(raw.rows, [&](int y) {
    const float* r = raw.ptr<float>(y);
    auto* q = raw16.ptr<std::uint16_t>(y);
    for (int x = 0; x < raw.cols; ++x) {
      q[x] = static_cast<std::uint16_t>(std::round(std::clamp<double>(r[x], 0.0, 1.0) * levels));
    }
  });
  return raw16;
}

// Demosaic (OpenCV Bayer), white balance, colour matrix, gamma 1/gamma -> 8-bit BGR.
cv::Mat DevelopRaw(const cv::Mat& raw16, const ColorCameraParams& p, const cv::Matx33d& ccm,
                   double levels) {
  const int W = raw16.cols, H = raw16.rows;
  cv::Mat demosaiced;  // OpenCV names Bayer patterns from the second row / column: BG = RGGB
  cv::cvtColor(raw16, demosaiced, cv::COLOR_BayerBG2RGB);
  cv::Mat out(H, W, CV_8UC3);
  float lut_gamma[4096];
  for (int i = 0; i < 4096; ++i) lut_gamma[i] = static_cast<float>(std::pow(i / 4095.0, 1.0 / p.gamma));
  ParallelRows(H, [&](int y) {
    const auto* d = demosaiced.ptr<cv::Vec<std::uint16_t, 3>>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < W; ++x) {
      cv::Vec3d cam(d[x][0] / levels * p.wb_gains[0], d[x][1] / levels * p.wb_gains[1],
                    d[x][2] / levels * p.wb_gains[2]);
      const cv::Vec3d rgb = ccm * cam;
      std::uint8_t bgr[3];
      for (int c = 0; c < 3; ++c) {
        const double v = std::clamp(rgb[c], 0.0, 1.0);
        // Gamma through a fine LUT with linear interpolation.
        const double s = v * 4095.0;
        const int i0 = std::min(4094, static_cast<int>(s));
        const double a = s - i0;
        const double g = (1 - a) * lut_gamma[i0] + a * lut_gamma[i0 + 1];
        bgr[2 - c] = static_cast<std::uint8_t>(std::round(g * 255.0));
      }
      o[x] = {bgr[0], bgr[1], bgr[2]};
    }
  });
  return out;
}

// `dst` (optional) may be clean_bgr itself: modes that work pixel by pixel then write
// into it (no allocation) and return it.
cv::Mat Simulate(const cv::Mat& clean_bgr, const cv::Mat* depth, const ColorCameraParams& p,
                 std::uint64_t seed, int frame_index, std::uint64_t sensor_id,
                 cv::Mat* dst = nullptr) {
  std::string err;
  if (!p.IsValid(&err)) throw std::invalid_argument("SimulateColorCamera: " + err);
  if (clean_bgr.empty()) return clean_bgr.clone();
  if (clean_bgr.type() != CV_8UC3) {
    throw std::invalid_argument("SimulateColorCamera: clean image must be CV_8UC3");
  }
  if (p.mode == ColorCameraParams::Mode::kNone) {
    return dst && dst->data == clean_bgr.data ? clean_bgr : clean_bgr.clone();
  }
  if (p.mode == ColorCameraParams::Mode::kGaussian) {
    return GaussianNoise(clean_bgr, p, FrameKey(seed, frame_index, sensor_id, kStreamGaussian), dst);
  }
  // ---- Pipeline, in linear RGB float. ----
  cv::Mat lin = ToLinearRgb(clean_bgr, p.gamma);
  if (p.vignetting > 0) Vignette(lin, p);
  if (p.defocus && depth && !depth->empty()) {
    if (depth->type() != CV_32F || depth->size() != lin.size()) {
      throw std::invalid_argument("SimulateColorCamera: depth must be CV_32F of the image size");
    }
    lin = Defocus(lin, *depth, p);
  }
  const cv::Matx33d ccm(p.color_matrix.data());
  cv::Mat raw = MosaicRaw(lin, p, ccm.inv());
  const NoiseLevels nl = DrawNoiseLevels(p, seed, frame_index, sensor_id);
  raw = AddPoissonGaussianNoise(raw, nl.lambda_s, nl.lambda_r,
                                FrameKey(seed, frame_index, sensor_id, kStreamShot));
  const double levels = std::ldexp(1.0, p.bit_depth) - 1.0;
  return DevelopRaw(QuantiseRaw(raw, levels), p, ccm, levels);
}

}  // namespace

bool ColorCameraParams::IsValid(std::string* error) const {
  const auto bad = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(gaussian_sigma >= 0)) return bad("sigma must be >= 0");
  if (!(vignetting >= 0 && vignetting <= 1)) return bad("vignetting must be in [0, 1]");
  if (!(vignetting_fx >= 0)) return bad("vignetting_fx must be >= 0");
  if (!(focus_distance_m > 0)) return bad("focus_distance_m must be > 0");
  if (!(focal_length_mm > 0) || !(focal_length_mm < focus_distance_m * 1000.0))
    return bad("focal_length_mm must be > 0 and shorter than the focus distance");
  if (!(f_number > 0)) return bad("f_number must be > 0");
  if (!(pixel_pitch_um > 0)) return bad("pixel_pitch_um must be > 0");
  if (!(lambda_s >= 0 && lambda_s < 1)) return bad("lambda_s must be in [0, 1)");
  if (!(lambda_s_min > 0 && lambda_s_max >= lambda_s_min && lambda_s_max < 1))
    return bad("need 0 < lambda_s_min <= lambda_s_max < 1");
  if (!(lambda_r_jitter >= 0)) return bad("lambda_r_jitter must be >= 0");
  if (bit_depth < 8 || bit_depth > 12) return bad("bit_depth must be in [8, 12]");
  for (double g : wb_gains) if (!(g > 0)) return bad("wb_gains must be > 0");
  const cv::Matx33d m(color_matrix.data());
  if (!(std::abs(cv::determinant(m)) > 1e-9)) return bad("color_matrix must be invertible");
  if (!(gamma > 0)) return bad("gamma must be > 0");
  if (!(exposure_s >= 0 && exposure_s <= 10)) return bad("exposure_s must be in [0, 10]");
  if (motion_blur_subframes < 1 || motion_blur_subframes > 256)
    return bad("motion_blur_subframes must be in [1, 256]");
  return true;
}

ColorCameraParams ParseColorCameraParams(const JsonCursor& c) {
  using sim_json::ReadBool;
  using sim_json::ReadInts;
  using sim_json::ReadNumbers;
  const JsonObject o(c, {"mode", "sigma", "vignetting", "vignetting_fx", "defocus",
                         "focus_distance_m", "focal_length_mm", "f_number", "pixel_pitch_um",
                         "lambda_s", "lambda_s_min", "lambda_s_max", "lambda_r_jitter",
                         "bit_depth", "wb_gains", "color_matrix", "gamma", "motion_blur",
                         "exposure_s", "motion_blur_subframes", "motion_blur_jitter"});
  ColorCameraParams p;
  if (const auto m = o.Optional("mode")) {
    const std::string mode = m->String();
    if (mode == "none") p.mode = ColorCameraParams::Mode::kNone;
    else if (mode == "gaussian") p.mode = ColorCameraParams::Mode::kGaussian;
    else if (mode == "pipeline") p.mode = ColorCameraParams::Mode::kPipeline;
    else m->Fail("must be none, gaussian or pipeline, got \"" + mode + "\"");
  }
  ReadNumbers(o, {{"sigma", &p.gaussian_sigma},
                  {"vignetting", &p.vignetting},
                  {"vignetting_fx", &p.vignetting_fx},
                  {"focus_distance_m", &p.focus_distance_m},
                  {"focal_length_mm", &p.focal_length_mm},
                  {"f_number", &p.f_number},
                  {"pixel_pitch_um", &p.pixel_pitch_um},
                  {"lambda_s", &p.lambda_s},
                  {"lambda_s_min", &p.lambda_s_min},
                  {"lambda_s_max", &p.lambda_s_max},
                  {"lambda_r_jitter", &p.lambda_r_jitter},
                  {"gamma", &p.gamma},
                  {"exposure_s", &p.exposure_s}});
  ReadInts(o, {{"bit_depth", &p.bit_depth}, {"motion_blur_subframes", &p.motion_blur_subframes}});
  ReadBool(o, "defocus", &p.defocus);
  ReadBool(o, "motion_blur", &p.motion_blur);
  ReadBool(o, "motion_blur_jitter", &p.motion_blur_jitter);
  if (const auto v = o.Optional("wb_gains")) {
    const std::vector<double> g = v->Doubles(3);
    std::copy(g.begin(), g.end(), p.wb_gains.begin());
  }
  if (const auto v = o.Optional("color_matrix")) {
    const std::vector<double> m = v->Doubles(9);
    std::copy(m.begin(), m.end(), p.color_matrix.begin());
  }
  std::string err;
  if (!p.IsValid(&err)) sim_json::FailInvalid(c, err);
  return p;
}

ColorCameraParams ParseColorCameraParams(const std::string& text, const std::string& where) {
  const Json j = sim_json::ParseJsonObjectText(text, where);
  return ParseColorCameraParams(JsonCursor{&j, where, ""});
}

NoiseLevels DrawNoiseLevels(const ColorCameraParams& p, std::uint64_t seed, int frame_index,
                            std::uint64_t sensor_id) {
  NoiseLevels n;
  const std::uint64_t key = FrameKey(seed, frame_index, sensor_id, kStreamLevels);
  double jitter = 0;
  if (p.lambda_s > 0) {
    n.lambda_s = p.lambda_s;  // fixed: lambda_r from the fit, no jitter
  } else {
    const double lo = std::log(p.lambda_s_min), hi = std::log(p.lambda_s_max);
    n.lambda_s = std::exp(lo + (hi - lo) * UniformFromKey(HashKey({key, 1})));
    jitter = p.lambda_r_jitter * NormalFromKey(HashKey({key, 2}));
  }
  n.lambda_r = std::exp(2.18 * std::log(n.lambda_s) + 1.20 + jitter);
  return n;
}

cv::Mat AddPoissonGaussianNoise(const cv::Mat& linear, double lambda_s, double lambda_r,
                                std::uint64_t key) {
  CV_Assert(linear.depth() == CV_32F);
  cv::Mat out(linear.size(), linear.type());
  const int cols = linear.cols * linear.channels();
  const double sigma_r = std::sqrt(std::max(0.0, lambda_r));
  // Keys HashKey({stream key, idx}), idx = y cols + i (KeyStream::Pixel).
  const KeyStream shot(HashKey({key, kStreamShot}));
  const KeyStream read(HashKey({key, kStreamRead}));
  ParallelRows(linear.rows, [&](int y) {
    const float* in = linear.ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int i = 0; i < cols; ++i) {
      const std::uint64_t idx = static_cast<std::uint64_t>(y) * cols + i;
      double v = std::max(0.0, static_cast<double>(in[i]));
      if (lambda_s > 0) v = lambda_s * PoissonFromKey(v / lambda_s, shot.Pixel(idx));
      if (sigma_r > 0) v += sigma_r * ZigguratNormal(read.Pixel(idx));
      o[i] = static_cast<float>(v);
    }
  });
  return out;
}

cv::Mat SimulateColorCamera(const cv::Mat& clean_bgr, const ColorCameraParams& params,
                            std::uint64_t seed, int frame_index, std::uint64_t sensor_id) {
  return Simulate(clean_bgr, nullptr, params, seed, frame_index, sensor_id);
}

cv::Mat SimulateColorCamera(const cv::Mat& clean_bgr, const cv::Mat& depth,
                            const ColorCameraParams& params, std::uint64_t seed,
                            int frame_index, std::uint64_t sensor_id) {
  return Simulate(clean_bgr, &depth, params, seed, frame_index, sensor_id);
}

std::vector<double> MotionBlurTimes(const ColorCameraParams& p, std::uint64_t seed,
                                    int frame_index, std::uint64_t sensor_id) {
  if (!p.motion_blur || p.motion_blur_subframes <= 1 || !(p.exposure_s > 0)) return {0.0};
  const int n = p.motion_blur_subframes;
  const double o =
      p.motion_blur_jitter ? KeyUniform(HashKey({FrameKey(seed, frame_index, sensor_id, kStreamMotion), 0}))
                           : 0.5;
  std::vector<double> t(n);
  for (int k = 0; k < n; ++k) t[k] = ((k + o) / n - 0.5) * p.exposure_s;
  return t;
}

cv::Mat AverageExposure(const std::vector<cv::Mat>& subframes, double gamma) {
  if (subframes.empty()) throw std::invalid_argument("AverageExposure: no sub-frames");
  if (subframes.size() == 1) return subframes[0];
  const cv::Mat& first = subframes[0];
  for (const cv::Mat& m : subframes) {
    if (m.type() != CV_8UC3 || m.size() != first.size()) {
      throw std::invalid_argument("AverageExposure: sub-frames must be CV_8UC3 of one size");
    }
  }
  float lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(std::pow(i / 255.0, gamma));
  const double inv_n = 1.0 / static_cast<double>(subframes.size());
  const double inv_gamma = 1.0 / gamma;
  const int n = first.cols * 3;
  cv::Mat out(first.size(), CV_8UC3);
  ParallelRows(first.rows, [&](int y) {
    std::vector<double> acc(n, 0.0);
    for (const cv::Mat& m : subframes) {  // fixed order: identical for any thread count
      const std::uint8_t* in = m.ptr<std::uint8_t>(y);
      for (int i = 0; i < n; ++i) acc[i] += lut[in[i]];
    }
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int i = 0; i < n; ++i) {
      const double v = std::pow(std::clamp(acc[i] * inv_n, 0.0, 1.0), inv_gamma) * 255.0;
      o[i] = static_cast<std::uint8_t>(v + 0.5);
    }
  });
  return out;
}

void SimulateColorCameraInPlace(cv::Mat& bgr, const cv::Mat& depth,
                                const ColorCameraParams& params, std::uint64_t seed,
                                int frame_index, std::uint64_t sensor_id) {
  cv::Mat out = Simulate(bgr, &depth, params, seed, frame_index, sensor_id, &bgr);
  if (out.data != bgr.data) bgr = out;
}

}  // namespace testbed
