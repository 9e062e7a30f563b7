#pragma once
// Faithful stereo (SENSORS.md section 3): render a left / right pair, optionally lit by
// a fixed random IR dot pattern from an emitter between the cameras, and match it with
// OpenCV StereoSGBM (BlenderProc's settings by default).
//
//   StereoMatchParams p = ParseStereoMatchParams(R"({"active": true})", "zed_2k");
//   StereoMatchResult r = RenderAndMatchStereo(renderer, scene.cameras[0], 0.12, p, seed, 0);
//   r.depth_measured;  // CV_32F metres in the LEFT camera frame, 0 = invalid
//
// The right camera is the left translated by +baseline along the left camera's x axis;
// disparity d = x_left - x_right > 0, z = f b / d.
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>

#include "scenes/scene.h"

namespace testbed {

class Renderer;
struct JsonCursor;  // core/json_reader.h

struct StereoMatchParams {
  // OpenCV StereoSGBM (BlenderProc defaults).
  int min_disparity = 0;
  // true: min_disparity = floor(f b / max_depth) - 1 (the sensor's range bounds the search).
  bool auto_min_disparity = false;
  int num_disparities = 0;  // multiple of 16; 0 = enough for min_depth (f b / min_depth), <= W/2
  int block_size = 5;
  // SGBM smoothness penalties; 0 = OpenCV's recommendation for the grey pair (8 and 32
  // x block_size^2). BlenderProc's 8*3*7^2 / 32*3*7^2 assume 3 channels and a 7x7 block.
  int p1 = 8 * 3 * 7 * 7;
  int p2 = 32 * 3 * 7 * 7;
  int disp12_max_diff = -1;
  int uniqueness_ratio = 15;
  int speckle_window_size = 0;
  int speckle_range = 2;
  int pre_filter_cap = 63;
  enum class Mode { kSgbm, kHh, kSgbm3Way, kHh4 };
  Mode mode = Mode::kHh;
  // Active stereo: fixed random dot pattern from an emitter at baseline / 2.
  bool active = false;
  int dots_at_1280x720 = 25600;  // scaled by image area
  double dot_radius_px = 1.0;    // in the emitter image (emitter has the left intrinsics)
  double dot_intensity = 0.6;    // added to the IR value [0,1] of a lit point
  std::uint64_t pattern_seed = 0xD075u;  // fixed per preset: the pattern never changes
  // IR image noise: N(0, ir_noise_sigma^2) on [0,1] grey values, per camera and pixel.
  double ir_noise_sigma = 0.0;
  // Sub-pixel stage after SGBM. kSgbm: OpenCV's own parabola on the aggregated cost (it
  // locks towards whole pixels). kZnccParabola / kZnccEquiangular: per valid pixel, ZNCC
  // of a subpixel_window^2 window between the pair at the integer disparities d-1, d, d+1
  // around SGBM's rounded d, then a parabola / an equiangular (symmetric V) line fit
  // through the three scores (as a D4xx ASIC refines sub-pixel).
  enum class Subpixel { kSgbm, kZnccParabola, kZnccEquiangular };
  Subpixel subpixel = Subpixel::kSgbm;
  int subpixel_window = 11;  // odd, 3..15 (11: chosen on seeds 1-10, see SENSORS.md 7)
  // A pixel whose ZNCC peak is below this (little texture: noise decides), or whose fit
  // lies more than 1 px from SGBM's disparity, keeps SGBM's value.
  double subpixel_min_score = 0.3;
  bool IsValid(std::string* error) const;
};

// Strict parse; keys are the field names above (mode: "sgbm"|"hh"|"sgbm_3way"|"hh4";
// subpixel: "sgbm"|"zncc_parabola"|"zncc_equiangular").
// Errors: JsonError "WHERE: /key: constraint".
StereoMatchParams ParseStereoMatchParams(const std::string& json_object_text,
                                         const std::string& where);
// Same from a position in a parsed document (core/json_reader.h; errors name its path).
StereoMatchParams ParseStereoMatchParams(const JsonCursor& object);

struct StereoMatchResult {
  cv::Mat left, right;          // CV_8U IR / grey images as matched
  cv::Mat disparity_measured;   // CV_32F px, 0 = invalid
  cv::Mat depth_measured;       // CV_32F metres (left camera z), 0 = invalid
  cv::Mat disparity_exact;      // CV_32F px from the exact left depth, 0 = no surface
  cv::Mat depth_exact;          // CV_32F metres, exact left depth
  cv::Mat invalid_reason;       // CV_8U: 0 valid, 1 no surface, 6 stereo mismatch
  double render_ms = 0, match_ms = 0;
  double subpixel_ms = 0;     // the sub-pixel stage (0 for kSgbm); match_ms excludes it
  int subpixel_refined = 0;   // pixels the ZNCC stage refined (the rest keep SGBM's value)
};

// Renderer must have the scene set. left.intrinsics are used for both cameras.
// The ZNCC sub-pixel stage alone (params.subpixel kZncc*): from SGBM's CV_16S disparity
// (x16, <= 0 = invalid) of the CV_8U pair, *disparity_px (CV_32F px, 0 = invalid) with
// every valid pixel refined where the window fits both images and the ZNCC has an interior
// peak at d0 or d0 +- 1 (the rest keep SGBM's value). Returns the number refined.
// Deterministic for any thread count (integer window sums, exact in float).
int RefineSubpixelZncc(const cv::Mat& left, const cv::Mat& right, const cv::Mat& disparity_x16,
                       const StereoMatchParams& params, cv::Mat* disparity_px);

StereoMatchResult RenderAndMatchStereo(const Renderer& renderer, const CameraSpec& left,
                                       double baseline_m, const StereoMatchParams& params,
                                       std::uint64_t seed, int frame_index);

}  // namespace testbed
