// Sensor framework: presets (strict JSON), the simulator and the ideal model
// (sim/sensor.h). The depth models live in sensor_structured_light.cc, sensor_tof.cc and
// sensor_stereo.cc; they share sensor_internal.h.
#include "sim/sensor.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "models/model_library.h"
#include "sim/color_camera.h"
#include "sim/lens.h"
#include "sim/sensor_internal.h"

namespace testbed {


const char* DepthInvalidName(DepthInvalid r) {
  switch (r) {
    case DepthInvalid::kValid: return "valid";
    case DepthInvalid::kNoSurface: return "no_surface";
    case DepthInvalid::kOutOfRange: return "out_of_range";
    case DepthInvalid::kProjectorShadow: return "projector_shadow";
    case DepthInvalid::kGrazingAngle: return "grazing_angle";
    case DepthInvalid::kDarkOrSpecular: return "dark_or_specular";
    case DepthInvalid::kStereoMismatch: return "stereo_mismatch";
    case DepthInvalid::kEdgeFilter: return "edge_filter";
    case DepthInvalid::kMultipath: return "multipath";
  }
  return "unknown";
}

const char* SensorTypeName(SensorType t) {
  switch (t) {
    case SensorType::kIdeal: return "ideal";
    case SensorType::kStructuredLight: return "structured_light";
    case SensorType::kTimeOfFlight: return "tof";
    case SensorType::kStereo: return "stereo";
  }
  return "unknown";
}

std::uint64_t SensorIdOf(const std::string& camera_name) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : camera_name) {
    h ^= c;
    h *= 0x100000001B3ull;
  }
  return h;
}

// ---------------------------------------------------------------- model helpers ---------

double AxialSigmaNguyen(const StructuredLightParams& p, double z, double theta) {
  double s = p.axial_a + p.axial_b * (z - p.axial_c) * (z - p.axial_c);
  constexpr double kSixty = 60.0 * M_PI / 180.0;
  if (theta > kSixty) {
    const double t = std::min(theta, M_PI / 2 - 1e-3);
    s += 0.0001 * t * t / (std::sqrt(z) * (M_PI / 2 - t) * (M_PI / 2 - t));
  }
  return s;
}

double LateralSigmaNguyen(const StructuredLightParams& p, double theta) {
  const double t = std::min(std::max(theta, 0.0), M_PI / 2 - 1e-3);
  return p.lateral_a + p.lateral_b * t / (M_PI / 2 - t);
}

namespace {
// Variance (m^2) of the disparity noise and quantisation at z.
double DisparityPartVariance(const StructuredLightParams& p, double f_px, double z) {
  const double fb = f_px * p.baseline_m;
  const double dn = z * z * p.disparity_noise_px / fb;
  const double dz = z * z * p.disparity_step_px / fb;
  return dn * dn + dz * dz / 12.0;
}
}  // namespace

double AxialDrawSigma(const StructuredLightParams& p, double f_px, double z, double theta) {
  const double s = AxialSigmaNguyen(p, z, theta);
  if (!p.axial_is_total) return s;
  return std::sqrt(std::max(0.0, s * s - DisparityPartVariance(p, f_px, z)));
}

double ExpectedStructuredLightSigma(const StructuredLightParams& p, double f_px, double z,
                                    double theta) {
  const double ax = AxialDrawSigma(p, f_px, z, theta);
  return std::sqrt(ax * ax + DisparityPartVariance(p, f_px, z));
}

cv::Mat DotPattern(const StructuredLightParams& p, int width, int height) {
  cv::Mat m(height, width, CV_8U);
  for (int y = 0; y < height; ++y) {
    auto* row = m.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x) {
      row[x] = UniformFromKey(HashKey({p.dot_seed, static_cast<std::uint64_t>(x),
                                       static_cast<std::uint64_t>(y)})) < p.dot_density
                   ? 1
                   : 0;
    }
  }
  return m;
}

namespace sensor_internal {

float LinearLuminance(const std::uint8_t* bgr) {
  static const std::array<float, 256> lut = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(std::pow(i / 255.0, 2.2));
    return t;
  }();
  return 0.0722f * lut[bgr[0]] + 0.7152f * lut[bgr[1]] + 0.2126f * lut[bgr[2]];
}

void ExactReasons(const Frame& f, cv::Mat& depth_exact, cv::Mat& reason) {
  depth_exact = f.image.depth;
  const int H = depth_exact.rows, W = depth_exact.cols;
  reason.create(H, W, CV_8U);
  for (int y = 0; y < H; ++y) {
    const float* d = depth_exact.ptr<float>(y);
    const cv::Vec3f* n = f.gt.normals.empty() ? nullptr : f.gt.normals.ptr<cv::Vec3f>(y);
    auto* r = reason.ptr<std::uint8_t>(y);
    for (int x = 0; x < W; ++x) {
      if (d[x] > 0) {
        r[x] = static_cast<std::uint8_t>(DepthInvalid::kValid);
      } else {
        const bool hit = n && (n[x][0] != 0 || n[x][1] != 0 || n[x][2] != 0);
        r[x] = static_cast<std::uint8_t>(hit ? DepthInvalid::kOutOfRange
                                             : DepthInvalid::kNoSurface);
      }
    }
  }
}

cv::Mat PointsFromDepth(const CameraSpec& cam, const cv::Mat& depth, const RayDirs& dirs,
                        int threads) {
  cv::Mat pts;
  PointsFromDepth(cam, depth, dirs, threads, pts);
  return pts;
}

void PointsFromDepth(const CameraSpec& cam, const cv::Mat& depth, const RayDirs& dirs,
                     int threads, cv::Mat& pts) {
  const int H = depth.rows, W = depth.cols;
  pts.create(H, W, CV_32FC3);
  ForRows(threads, H, [&](int y) {
    const float* d = depth.ptr<float>(y);
    auto* p = pts.ptr<cv::Vec3f>(y);
    for (int x = 0; x < W; ++x) {
      const Eigen::Vector3f r = dirs.Dir(cam, x, y);
      p[x] = d[x] > 0 ? cv::Vec3f(r.x() * d[x], r.y() * d[x], d[x]) : cv::Vec3f(0, 0, 0);
    }
  });
}

}  // namespace sensor_internal

// ---------------------------------------------------------------- simulator -------------

using namespace sensor_internal;

SensorSimulator::SensorSimulator(const Renderer& renderer, SensorPreset preset)
    : renderer_(renderer), preset_(std::move(preset)) {}

CameraSpec ApplyPresetToCamera(const CameraSpec& camera, const SensorPreset& preset) {
  CameraSpec c = camera;
  if (preset.intrinsics) c.intrinsics = *preset.intrinsics;
  c.min_depth_m = std::max(c.min_depth_m, preset.min_depth_m);
  c.max_depth_m = std::min(c.max_depth_m, preset.max_depth_m);
  return c;
}

CameraSpec SensorSimulator::EffectiveCamera(const CameraSpec& camera) const {
  return ApplyPresetToCamera(camera, preset_);
}

namespace sensor_internal {

Eigen::Vector3f RayDirs::Dir(const CameraSpec& cam, int u, int v) const {
  if (table) return table->Dir(u, v);
  const CameraIntrinsics& in = cam.intrinsics;
  return {(static_cast<float>(u) - static_cast<float>(in.cx)) / static_cast<float>(in.fx),
          (static_cast<float>(v) - static_cast<float>(in.cy)) / static_cast<float>(in.fy),
          1.0f};
}

Frame RenderWith(const Renderer& renderer, const CameraSpec& cam, const RenderOptions& o,
                 const RayDirs& dirs) {
  if (dirs.table) return renderer.Render(cam, o, *dirs.table);
  return renderer.Render(cam, o);
}

}  // namespace sensor_internal

Eigen::Isometry3d CameraMotion::PoseAt(const Eigen::Isometry3d& world_from_cam, double t) const {
  Eigen::Isometry3d p = world_from_cam;
  const double angle = angular_radps_in_world.norm() * t;
  if (angle != 0) {
    const Eigen::AngleAxisd r(angle, angular_radps_in_world.normalized());
    p.linear() = r.toRotationMatrix() * world_from_cam.linear();
  }
  p.translation() = world_from_cam.translation() + linear_mps_in_world * t;
  return p;
}

namespace {
// BOP's px_count_valid: the amodal mask's pixels with valid depth in the depth image the
// dataset writes, i.e. the sensor's (bop_toolkit calc_gt_info). The renderer counted it
// on the exact depth; px_count_visib stays the exact first hit.
// Each mask is scanned inside its amodal box only (bbox_obj [x, y, w, h] with w = xmax -
// xmin, which holds every pixel of the mask), so the cost follows the instances' areas,
// not their count times the image.
void CountValidOnSensorDepth(SensorFrame& out) {
  const cv::Mat& depth = out.frame.image.depth;
  if (depth.empty()) return;
  const cv::Rect image(0, 0, depth.cols, depth.rows);
  for (InstanceGt& g : out.frame.gt.instances) {
    if (g.mask.empty() || g.mask.size() != depth.size()) continue;
    const auto& b = g.bbox_obj;
    const cv::Rect box =
        b[2] >= 0 && b[3] >= 0 ? cv::Rect(b[0], b[1], b[2] + 1, b[3] + 1) & image : image;
    int n = 0;
    for (int y = box.y; y < box.y + box.height; ++y) {
      const std::uint8_t* m = g.mask.ptr<std::uint8_t>(y);
      const float* d = depth.ptr<float>(y);
      for (int x = box.x; x < box.x + box.width; ++x) n += m[x] != 0 && d[x] > 0;
    }
    g.px_count_valid = n;
  }
}
}  // namespace

SensorFrame SensorSimulator::Capture(const CameraSpec& camera, const RenderOptions& options,
                                     std::uint64_t seed, int frame_index) const {
  return Capture(camera, options, seed, frame_index, CameraMotion{});
}

SensorFrame SensorSimulator::Capture(const CameraSpec& camera, const RenderOptions& options,
                                     std::uint64_t seed, int frame_index,
                                     const CameraMotion& motion) const {
  const CameraSpec cam = EffectiveCamera(camera);
  CaptureContext ctx;
  ctx.renderer = &renderer_;
  ctx.preset = &preset_;
  ctx.cam = cam;
  ctx.options = options;
  ctx.seed = seed;
  ctx.frame_index = frame_index;
  ctx.sensor_id = SensorIdOf(camera.name);
  std::shared_ptr<RayTable> table;
  if (preset_.effects.distortion && preset_.distortion && !preset_.distortion->IsZero()) {
    table = std::make_shared<RayTable>(MakeRayTable(cam.intrinsics, *preset_.distortion));
  }
  ctx.dirs.table = table.get();

  // The exact render: GT, the clean colour, normals (angles, reasons), and for the
  // active sensors that light the scene themselves the IR reflectance (their return does
  // not depend on the scene's visible lights).
  RenderOptions ro = options;
  ro.depth = true;
  ro.normals = true;
  ro.color = options.color;
  ro.ir_reflectance = options.ir_reflectance || preset_.type == SensorType::kStructuredLight;
  if (preset_.photoreal) {
    ro.color_mode = RenderOptions::ColorMode::kPhotoreal;
    ro.photoreal = preset_.photoreal_options;
    ro.photoreal.seed = HashKey({seed, static_cast<std::uint64_t>(frame_index), ctx.sensor_id,
                                 preset_.photoreal_options.seed, 0x9E07ull});
  }
  SensorFrame out;
  out.frame = RenderWith(renderer_, cam, ro, ctx.dirs);
  ExactReasons(out.frame, out.depth_exact, out.invalid_reason);

  switch (preset_.type) {
    case SensorType::kIdeal:
      out.frame.image.depth = out.depth_exact.clone();
      break;
    case SensorType::kStructuredLight:
      ApplyStructuredLight(ctx, out);
      break;
    case SensorType::kTimeOfFlight:
      ApplyTimeOfFlight(ctx, out);
      break;
    case SensorType::kStereo:
      ApplyStereo(ctx, out);
      break;
  }

  if (options.color && preset_.effects.color && preset_.color &&
      !out.frame.image.color.empty()) {
    const ColorCameraParams& cp = *preset_.color;
    const std::uint64_t color_id =
        HashKey({ctx.sensor_id, static_cast<std::uint64_t>(SensorStream::kColor)});
    if (cp.motion_blur && !motion.IsStatic()) {
      // Sub-frame renders (colour only) at the poses of the exposure's sample times.
      const std::vector<double> times = MotionBlurTimes(cp, seed, frame_index, color_id);
      if (times.size() > 1) {
        RenderOptions so;
        so.color = true;
        so.depth = false;
        so.ground_truth = false;
        so.normals = false;
        so.object_coords = false;
        so.shadows = options.shadows;
        so.threads = options.threads;
        std::vector<cv::Mat> subs;
        subs.reserve(times.size());
        for (double t : times) {
          CameraSpec ct = cam;
          ct.world_from_cam = motion.PoseAt(cam.world_from_cam, t);
          subs.push_back(RenderWith(renderer_, ct, so, ctx.dirs).image.color);
        }
        out.frame.image.color = AverageExposure(subs, cp.gamma);
      }
    }
    SimulateColorCameraInPlace(out.frame.image.color, out.depth_exact, cp, seed, frame_index,
                               color_id);
  }
  CountValidOnSensorDepth(out);
  if (!options.color) out.frame.image.color.release();
  if (!options.normals) out.frame.gt.normals.release();
  if (!options.ir_reflectance) out.frame.gt.ir_reflectance.release();
  if (!options.depth) out.frame.image.depth.release();
  return out;
}

}  // namespace testbed
