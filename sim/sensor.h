#pragma once
// Sensor models (SENSORS.md): turn an exact render into what a real depth sensor would
// deliver, with a per-pixel reason for every invalid depth value.
//
//   SensorPreset p = LoadSensorPreset("kinect_v1");      // or a path to a JSON file
//   SensorSimulator sim(renderer, p);                    // renderer has SetScene'd
//   SensorFrame f = sim.Capture(scene.cameras[0], RenderOptions{}, seed, frame_index);
//   f.frame.image.depth;   // measured depth (CV_32F metres, 0 = invalid)
//   f.depth_exact;         // exact depth of the same pixels
//   f.invalid_reason;      // CV_8U DepthInvalid per pixel
//
// Ground truth (ids, masks, poses, normals, object coordinates) always comes from the
// exact render. Every random draw is keyed by (seed, frame, sensor, stream, pixel) with
// one fixed stream per effect (SensorStream), so switching an effect off leaves the other
// effects' noise unchanged, and the output is identical for any thread count.
//
// Preset files (assets/sensors/NAME.json): see assets/sensors/README.md for every key.
// Parsing is strict (core/json_reader.h): an unknown key, a wrong type or a value out of
// range throws JsonError "FILE: /json/path: constraint".
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "scenes/scene.h"
#include "sim/color_camera.h"
#include "sim/frame.h"
#include "sim/renderer.h"
#include "sim/lens.h"
#include "sim/renderer.h"
#include "sim/stereo_matching.h"

namespace testbed {

// Why a pixel has no depth (0 = it has). Stored as CV_8U codes.
enum class DepthInvalid : std::uint8_t {
  kValid = 0,
  kNoSurface = 1,        // the ray hit nothing
  kOutOfRange = 2,       // outside the sensor's [min, max] range
  kProjectorShadow = 3,  // the emitter does not see the point (structured light)
  kGrazingAngle = 4,     // surface too oblique to the viewing ray
  kDarkOrSpecular = 5,   // too little return (dark albedo, low ToF amplitude, saturation)
  kStereoMismatch = 6,   // stereo: occluded in the other view / matching failed
  kEdgeFilter = 7,       // removed by a window / edge (flying pixel) filter
  kMultipath = 8,        // ToF: ambiguous depth, indirect / direct amplitude too high
};
constexpr int kNumDepthInvalid = 9;
const char* DepthInvalidName(DepthInvalid r);  // "valid", "no_surface", ...

enum class SensorType { kIdeal, kStructuredLight, kTimeOfFlight, kStereo };
const char* SensorTypeName(SensorType t);  // "ideal", "structured_light", "tof", "stereo"

// Random streams, one per effect (the `stream` part of every key). Fixed numbers: do
// not renumber, datasets depend on them.
enum class SensorStream : std::uint64_t {
  kLateralShift = 1,   // structured light: per-pixel (dx, dy) shift
  kAxialNoise = 2,     // structured light: Nguyen axial noise on z
  kGrazingDropout = 3,
  kDarkDropout = 4,
  kDisparityNoise = 5,  // structured light: SimKinect disparity noise before re-quantising
  kTofTaps = 6,        // ToF: Poisson + read noise of the four taps
  kStereoNoise = 7,    // cheap stereo: z noise
  kColor = 8,          // handed to SimulateColorCamera as part of its sensor id
  kTofMultipath = 9,   // ToF: jitter of the multipath virtual point lights in their cells
};

// Structured light (SENSORS.md section 1). Defaults: Kinect v1.
struct StructuredLightParams {
  double baseline_m = 0.075;      // emitter at camera origin + baseline along camera x
  // The projector's image is the depth camera's widened by this many pixels on every
  // side (real projectors cover more than the camera) [design]; points outside: shadow.
  double projector_margin_px = 40;
  // A scanner's projector is aimed to cover its working volume: toed in so that its axis
  // crosses the camera's at projector_converge_m (0 = parallel axes, Kinect), with a
  // field of view projector_fov_scale x the camera's (focal / scale) [design].
  double projector_converge_m = 0;
  double projector_fov_scale = 1;
  double focal_px = 0;            // f of z = f b / d; 0 = the depth camera's fx
  double disparity_step_px = 0.125;  // 1/8 px sub-pixel lattice
  // Nguyen et al. 2012 axial noise sigma_z = a + b (z - c)^2 (+ angle term above 60 deg).
  double axial_a = 0.0012, axial_b = 0.0019, axial_c = 0.4;
  // Per-pixel shift std lateral_a + lateral_b theta / (pi/2 - theta) px (Nguyen's form of
  // sigma_L): the SimKinect shift (bilinear resampling of depth). lateral_a 0.5 px is
  // SimKinect's own shift; the window over the dot pattern adds the rest of the edge
  // jitter, so the delivered total is Nguyen's 0.8 px (SENSORS.md section 7, issue 18).
  double lateral_a = 0.5, lateral_b = 0.035;
  double grazing_start_deg = 70, grazing_end_deg = 85;  // dropout probability 0 -> 1
  // Nguyen's sigma_z was fitted to measured depth: it is the TOTAL, disparity
  // quantisation and noise included. With axial_is_total the axial draw has std
  // sqrt(max(0, sigma_N^2 - (z^2 sigma_dn / fb)^2 - dz^2 / 12)) (dz = z^2 step / fb), so
  // the delivered depth's std is sigma_N (the draw's size does not depend on which other
  // effects are on). false: sigma_N is drawn and the other two add on top.
  bool axial_is_total = true;
  // IR return (the projector lights the scene itself; independent of the visible room
  // light): E = cos(theta_p) (ir_ref_m / r_p)^2 is the projector's irradiance relative to
  // a head-on surface at ir_ref_m (r_p, theta_p: distance and incidence angle from the
  // projector), the return is rho_ir E (rho_ir: FrameGroundTruth::ir_reflectance, from
  // Material::ir_reflectance or the albedo). Invalid (kDarkOrSpecular) when the return is
  // below ir_return_min, or when E is below ir_min_contrast x ambient_ir (ambient IR,
  // e.g. sunlight, in units of the projector's irradiance at ir_ref_m; 0 indoors).
  double ir_return_min = 0.0015, ir_ref_m = 0.8, ambient_ir = 0.0, ir_min_contrast = 0.5;
  // One surface or two: a pixel takes its own exact depth (and its window centre's noise)
  // when the centre's / shift source's exact disparity is within this many px of the
  // pixel's tangent-plane prediction; otherwise (a depth edge) the other pixel's depth
  // (flying pixels, edge jitter). A real correlation window measures the local surface:
  // on a slanted plane the lateral shift and the centre offset move no depth [design].
  double surface_tolerance_px = 0.25;
  // SimKinect 9x9 window filter over a fixed dot pattern.
  int window_size = 9;                 // odd
  double window_valid_ratio = 1.2;     // keep if valid dots > n / ratio
  double window_inlier_px = 0.1;       // |d - mean| w < this, w = 1 / (1.44 r^2)
  double window_fill_radius2 = 9;      // gather radius^2 (px^2)
  double dot_density = 0.2;            // fraction of pixels that are dots
  std::uint64_t dot_seed = 0xD075;     // the fixed dot pattern
  double disparity_noise_px = 1.0 / 48.0;  // SimKinect N(0,1)/6 in 1/8-px units
};

// Time of flight (SENSORS.md section 2). Defaults: Azure Kinect NFOV unbinned.
struct TofParams {
  double modulation_hz = 10e6;
  double contrast = 0.75;            // A / B of the signal
  double power = 2.0e6;              // P of A = P rho cos(theta) / r^2 (electrons m^2)
  double ambient_electrons = 200;    // background per tap
  double read_noise_electrons = 30;  // std per tap
  double full_well_electrons = 4.0e7;
  double amplitude_threshold = 2000; // electrons; below: kDarkOrSpecular
  int supersample = 3;               // N x N sub-rays per pixel (flying pixels)
  // Edge (flying pixel) filter: invalid where the 3x3 depth spread exceeds
  // edge_max_delta_m + edge_noise_sigmas * sigma, sigma = the pixel's noise estimated
  // from its measured amplitude and offset (so noise alone does not trigger it).
  bool edge_filter = true;
  double edge_max_delta_m = 0.05;
  double edge_noise_sigmas = 6;
  // One-bounce multipath (SENSORS.md 2, [design]): the emitter (at the camera centre)
  // lights what the camera sees; multipath_grid^2 virtual point lights (VPLs), one at a
  // jittered pixel of each cell of a grid over the image, re-emit that light diffusely
  // (Keller 1997, "Instant radiosity"), and every pixel's taps get each VPL's return at
  // its phase of the path r_vpl + |x - vpl| + r_x. A pixel whose indirect / direct
  // amplitude exceeds multipath_ambiguous_ratio is invalid (kMultipath: Azure Kinect's
  // "ambiguous depth"). Costs multipath_grid^2 shadow-ray passes; off by default.
  bool multipath = false;
  int multipath_grid = 8;                 // 8 x 8 = 64 VPLs
  double multipath_ambiguous_ratio = 0.3;
  bool multipath_visibility = true;       // shadow ray pixel -> VPL (off: all visible)
  // Near field: the 3^L x 3^L pixels around every pixel are gathered patch by patch (the
  // 3 x 3 pixels from their sub-rays, then rings of 3, 9, 27 .. px blocks, 2 x 2 samples
  // each; no shadow ray) instead of through the VPLs, whose cells are too coarse for a
  // concave corner's 1 / d^2 kernel (issue 18); 0 = VPLs only.
  int multipath_near_levels = 4;
};

// Stereo (SENSORS.md section 3), cheap mode parameters. Faithful mode uses
// SensorPreset::stereo_matching (sim/stereo_matching.h).
struct StereoParams {
  double baseline_m = 0.12;          // right camera at camera origin + baseline along x
  double sigma_disparity_px = 0.1;   // sigma_z = z^2 sigma_d / (f b)
  double disparity_step_px = 0.125;
  bool occlusion = true;  // points the right camera does not see -> kStereoMismatch
};

// Which effects run; an effect switched off costs nothing and leaves the others' noise
// unchanged.
struct SensorEffects {
  bool axial_noise = true;       // SL: Nguyen axial; stereo: z noise
  bool lateral_noise = true;     // SL: shift + bilinear resampling
  bool quantization = true;      // disparity lattice
  bool projector_shadow = true;  // SL
  bool grazing_dropout = true;   // SL (and ToF, stereo if enabled there)
  bool dark_dropout = true;      // SL
  bool window_filter = true;     // SL: SimKinect window filter
  bool disparity_noise = true;   // SL: SimKinect noise + re-quantisation
  bool tof_noise = true;         // ToF tap noise
  bool flying_pixels = true;     // ToF supersampling (off: 1 sub-ray)
  bool color = true;             // colour camera model (if "color" is given)
  bool distortion = true;        // lens distortion (if "distortion" is given)
};

struct SensorPreset {
  std::string name = "ideal";
  std::string source;  // file it was loaded from ("" = built in)
  SensorType type = SensorType::kIdeal;
  // Replaces the camera's intrinsics when set (the preset's native resolution).
  std::optional<CameraIntrinsics> intrinsics;
  // Sensor range (metres); intersected with the camera's own [min_depth, max_depth].
  double min_depth_m = 0.0, max_depth_m = 1e9;
  StructuredLightParams structured_light;
  TofParams tof;
  StereoParams stereo;
  bool faithful = false;  // stereo: render a pair and match (sim/stereo_matching.h)
  SensorEffects effects;
  // Sub-configs, parsed once at load (absent = the preset does not give them): the colour
  // camera (sim/color_camera.h), the lens distortion (sim/lens.h) and the faithful stereo
  // matcher (sim/stereo_matching.h; absent = its defaults).
  std::optional<ColorCameraParams> color;
  std::optional<Distortion> distortion;
  std::optional<StereoMatchParams> stereo_matching;
  // "color_mode": fast (Lambert) or photoreal (path tracer) colour; "photoreal": its knobs
  // (seed: drawn per capture from the capture seed, frame and sensor).
  bool photoreal = false;
  PhotorealOptions photoreal_options;

  bool IsIdeal() const { return type == SensorType::kIdeal; }
};

// Bare name -> AssetsDir()/sensors/NAME.json ("ideal" is also built in); anything with a
// '/' or ending in ".json" is a path. Throws std::runtime_error naming the file, the JSON
// path and the constraint.
SensorPreset LoadSensorPreset(const std::string& name_or_path);
// Strict parse of a preset JSON text; `where` prefixes error messages.
SensorPreset ParseSensorPreset(const std::string& json_text, const std::string& where);
// Names of assets/sensors/*.json plus "ideal", sorted, unique.
std::vector<std::string> ListSensorPresets();

// Nguyen et al. axial sigma (metres) at depth z (m) and angle theta (rad).
double AxialSigmaNguyen(const StructuredLightParams& p, double z, double theta);
// Lateral sigma (px).
double LateralSigmaNguyen(const StructuredLightParams& p, double theta);
// Std (m) of the structured-light depth on a plane at z seen at angle theta, all effects
// on: sqrt(axial^2 + (z^2 sigma_dn / (f b))^2 + dz^2 / 12), dz = z^2 step / (f b), where
// axial is the draw's std (so with axial_is_total: Nguyen's sigma, or the quantisation
// floor where that is larger).
double ExpectedStructuredLightSigma(const StructuredLightParams& p, double f_px, double z,
                                    double theta = 0.0);
// Std (m) of the axial draw at (z, theta): Nguyen's sigma, less the quantisation and
// disparity-noise parts when axial_is_total.
double AxialDrawSigma(const StructuredLightParams& p, double f_px, double z, double theta);
// The fixed dot pattern (CV_8U 0/1) of `p` at the given size, built from p.dot_seed.
cv::Mat DotPattern(const StructuredLightParams& p, int width, int height);

struct SensorFrame {
  Frame frame;            // frame.image.depth = measured, .color = simulated; gt = exact
  cv::Mat depth_exact;    // CV_32F metres, exact z (0 = no surface / out of range)
  cv::Mat invalid_reason; // CV_8U DepthInvalid, kValid where depth > 0
  cv::Mat disparity_exact, disparity_measured;  // CV_32F px, stereo / SL; else empty
  cv::Mat right_color;    // faithful stereo: the right image; else empty
  cv::Mat multipath_ratio;  // ToF with multipath: indirect / direct amplitude (CV_32F); else empty
};

// Motion of the camera during the colour exposure (for the colour camera's motion blur,
// ColorCameraParams::motion_blur), constant over it: velocity of the camera centre and
// angular velocity (unit axis x rad/s), both in the world frame, at the capture time.
struct CameraMotion {
  Eigen::Vector3d linear_mps_in_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_radps_in_world = Eigen::Vector3d::Zero();
  bool IsStatic() const { return linear_mps_in_world.isZero(0) && angular_radps_in_world.isZero(0); }
  // world_from_cam t seconds after the capture: centre c + v t, rotation exp([w t]) R.
  Eigen::Isometry3d PoseAt(const Eigen::Isometry3d& world_from_cam, double t) const;
};

// `camera` as `preset` sees it: the preset's intrinsics (if any) and the range
// [max(min_depth, preset min), min(max_depth, preset max)].
CameraSpec ApplyPresetToCamera(const CameraSpec& camera, const SensorPreset& preset);

class SensorSimulator {
 public:
  // `renderer` must outlive the simulator; its current scene is what Capture sees.
  SensorSimulator(const Renderer& renderer, SensorPreset preset);
  const SensorPreset& preset() const { return preset_; }

  // The camera as the preset sees it (intrinsics override, range intersected).
  CameraSpec EffectiveCamera(const CameraSpec& camera) const;

  // Renders `camera` (with the preset's intrinsics if it has any) and applies the sensor
  // model. options.depth / color select the outputs as for Renderer::Render; normals are
  // rendered internally when the model needs them and returned only when asked for.
  SensorFrame Capture(const CameraSpec& camera, const RenderOptions& options,
                      std::uint64_t seed, int frame_index) const;
  // Same with the camera moving during the exposure: with the preset's colour motion
  // blur on, the colour image averages sub-frame renders over the exposure (depth and
  // ground truth stay those of the capture time). A static `motion` gives exactly the
  // capture above.
  SensorFrame Capture(const CameraSpec& camera, const RenderOptions& options,
                      std::uint64_t seed, int frame_index, const CameraMotion& motion) const;

 private:
  const Renderer& renderer_;
  SensorPreset preset_;
};

// The per-camera `sensor` part of random keys (FNV-1a of the camera name).
std::uint64_t SensorIdOf(const std::string& camera_name);

}  // namespace testbed
