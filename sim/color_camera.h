#pragma once
// Colour camera image formation (SENSORS.md section 4) applied to a clean render.
//
//   ColorCameraParams p = ParseColorCameraParams(R"({"mode": "pipeline"})", "rgb");
//   cv::Mat noisy = SimulateColorCamera(frame.image.color, p, seed, frame_index, sensor_id);
//
// Pipeline order (in linear light, after un-gamma'ing the sRGB-ish render with 2.2):
// vignetting (cos^4) -> defocus (thin-lens CoC, needs depth) -> RGGB mosaic ->
// Poisson-Gaussian noise (Brooks et al. 2019) -> clip + quantise to bit_depth ->
// demosaic (OpenCV Bayer) -> white balance -> colour matrix -> gamma 1/2.2 -> 8 bit.
// Every random draw is keyed by (seed, frame, sensor, stream, pixel): identical output
// for any thread count.
#include <array>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>

namespace testbed {

struct ColorCameraParams {
  enum class Mode { kNone, kGaussian, kPipeline };
  Mode mode = Mode::kNone;
  // kGaussian: N(0, sigma^2) on [0,1] sRGB values per channel.
  double gaussian_sigma = 0.02;
  // kPipeline:
  double vignetting = 0.0;       // 0 = off, 1 = full cos^4 falloff of the off-axis angle
  double vignetting_fx = 0.0;    // focal length (px) for the cos^4 angle; 0 = image width
  // Defocus (needs the depth overload): thin lens, focal length in mm, f-number, pixel pitch.
  bool defocus = false;
  double focus_distance_m = 1.0;
  double focal_length_mm = 4.0;
  double f_number = 2.0;
  double pixel_pitch_um = 3.0;
  // Noise: lambda_s fixed (> 0) or log-uniform in [lambda_s_min, lambda_s_max] per frame
  // (lambda_s <= 0); ln lambda_r = 2.18 ln lambda_s + 1.20 (+ N(0, lambda_r_jitter^2)).
  double lambda_s = 0.0;
  double lambda_s_min = 1e-4, lambda_s_max = 1.2e-2;
  double lambda_r_jitter = 0.26;
  int bit_depth = 10;  // 8..12
  std::array<double, 3> wb_gains{1.0, 1.0, 1.0};  // R, G, B multipliers (after demosaic)
  std::array<double, 9> color_matrix{1, 0, 0, 0, 1, 0, 0, 0, 1};  // RGB row major
  double gamma = 2.2;
  bool IsValid(std::string* error) const;
};

// Strict parse; keys: mode ("none"|"gaussian"|"pipeline"), sigma, vignetting,
// vignetting_fx, defocus, focus_distance_m, focal_length_mm, f_number, pixel_pitch_um,
// lambda_s, lambda_s_min, lambda_s_max, lambda_r_jitter, bit_depth, wb_gains [3],
// color_matrix [9], gamma. Errors: std::runtime_error "WHERE/key: constraint".
ColorCameraParams ParseColorCameraParams(const std::string& json_object_text,
                                         const std::string& where);

// clean_bgr: CV_8UC3 BGR. Returns CV_8UC3 BGR of the same size.
cv::Mat SimulateColorCamera(const cv::Mat& clean_bgr, const ColorCameraParams& params,
                            std::uint64_t seed, int frame_index, std::uint64_t sensor_id);
// Same with a depth map (CV_32F metres, 0 = invalid) for defocus.
cv::Mat SimulateColorCamera(const cv::Mat& clean_bgr, const cv::Mat& depth,
                            const ColorCameraParams& params, std::uint64_t seed,
                            int frame_index, std::uint64_t sensor_id);

// The noise stage alone, in linear [0,1] (CV_32F, any channels), before clipping:
// y = lambda_s Poisson(x / lambda_s) + N(0, lambda_r). Poisson drawn by inversion for
// small means and by a normal approximation above 64 (keyed per pixel and channel).
cv::Mat AddPoissonGaussianNoise(const cv::Mat& linear, double lambda_s, double lambda_r,
                                std::uint64_t key);

// lambda_s, lambda_r (variance) used for a frame.
struct NoiseLevels { double lambda_s = 0, lambda_r = 0; };
NoiseLevels DrawNoiseLevels(const ColorCameraParams& params, std::uint64_t seed,
                            int frame_index, std::uint64_t sensor_id);

}  // namespace testbed
