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
#include <vector>

namespace testbed {

struct JsonCursor;  // core/json_reader.h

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
  // Motion blur (SENSORS.md 4, "temporal sub-samples"; applies to every mode): the clean
  // image is the average, in linear light (gamma above), of motion_blur_subframes renders
  // at the camera poses of times spread over the exposure, which is centred on the
  // capture time (so depth and ground truth, rendered at that time, sit at the centre of
  // the blur). SensorSimulator::Capture renders them when it is given a moving camera
  // (CameraMotion); a static camera (or subframes = 1) leaves the image unchanged.
  // Sub-frame k is at t_k = ((k + o) / n - 1/2) exposure_s: o = 1/2 without jitter, else
  // one uniform per frame (its own stream), which makes the average an unbiased estimate
  // of the continuous exposure. Averaging before the vignetting and defocus stages
  // (SENSORS.md puts blur after them) is exact for vignetting (a fixed per-pixel gain)
  // and close for defocus. [design] defaults: 10 ms, 8 sub-frames.
  bool motion_blur = false;
  double exposure_s = 0.01;
  int motion_blur_subframes = 8;  // 1..256
  bool motion_blur_jitter = true;
  bool IsValid(std::string* error) const;
};

// Strict parse; keys: mode ("none"|"gaussian"|"pipeline"), sigma, vignetting,
// vignetting_fx, defocus, focus_distance_m, focal_length_mm, f_number, pixel_pitch_um,
// lambda_s, lambda_s_min, lambda_s_max, lambda_r_jitter, bit_depth, wb_gains [3],
// color_matrix [9], gamma, motion_blur, exposure_s, motion_blur_subframes,
// motion_blur_jitter. Errors: JsonError "WHERE: /key: constraint".
ColorCameraParams ParseColorCameraParams(const std::string& json_object_text,
                                         const std::string& where);
// Same from a position in a parsed document (core/json_reader.h; errors name its path).
ColorCameraParams ParseColorCameraParams(const JsonCursor& object);

// clean_bgr: CV_8UC3 BGR. Returns CV_8UC3 BGR of the same size.
cv::Mat SimulateColorCamera(const cv::Mat& clean_bgr, const ColorCameraParams& params,
                            std::uint64_t seed, int frame_index, std::uint64_t sensor_id);
// Same with a depth map (CV_32F metres, 0 = invalid) for defocus.
cv::Mat SimulateColorCamera(const cv::Mat& clean_bgr, const cv::Mat& depth,
                            const ColorCameraParams& params, std::uint64_t seed,
                            int frame_index, std::uint64_t sensor_id);

// Same result written over `bgr` (CV_8UC3, the clean image on entry), without a new
// image where the mode allows (saves an allocation and its page faults per frame).
void SimulateColorCameraInPlace(cv::Mat& bgr, const cv::Mat& depth,
                                const ColorCameraParams& params, std::uint64_t seed,
                                int frame_index, std::uint64_t sensor_id);

// The noise stage alone, in linear [0,1] (CV_32F, any channels), before clipping:
// y = lambda_s Poisson(x / lambda_s) + N(0, lambda_r). Poisson drawn by inversion for
// small means and by a normal approximation above 64 (keyed per pixel and channel).
cv::Mat AddPoissonGaussianNoise(const cv::Mat& linear, double lambda_s, double lambda_r,
                                std::uint64_t key);

// Motion blur sub-frame times (seconds from the capture time, ascending), see
// ColorCameraParams::motion_blur; one entry {0} when motion blur is off.
std::vector<double> MotionBlurTimes(const ColorCameraParams& params, std::uint64_t seed,
                                    int frame_index, std::uint64_t sensor_id);
// Average of sub-frames (CV_8UC3 BGR, all the same size) in linear light (x^gamma),
// back to CV_8UC3 (rounded). One sub-frame: returned as is.
cv::Mat AverageExposure(const std::vector<cv::Mat>& subframes_bgr, double gamma);

// lambda_s, lambda_r (variance) used for a frame.
struct NoiseLevels { double lambda_s = 0, lambda_r = 0; };
NoiseLevels DrawNoiseLevels(const ColorCameraParams& params, std::uint64_t seed,
                            int frame_index, std::uint64_t sensor_id);

}  // namespace testbed
