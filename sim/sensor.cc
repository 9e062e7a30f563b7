// Sensor framework: presets (strict JSON), the simulator and the ideal model
// (sim/sensor.h). The depth models live in sensor_structured_light.cc, sensor_tof.cc and
// sensor_stereo.cc; they share sensor_internal.h.
#include "sim/sensor.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "models/model_library.h"
#include "sim/sensor_internal.h"

#if TESTBED_HAVE_LENS
#include "sim/lens.h"
#endif
#if TESTBED_HAVE_COLOR_CAMERA
#include "sim/color_camera.h"
#endif
#if TESTBED_HAVE_STEREO_MATCHING
#include "sim/stereo_matching.h"
#include "core/asset_paths.h"
#endif

namespace testbed {

using nlohmann::json;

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

// ---------------------------------------------------------------- preset parsing --------
namespace {

// Strict reader of one JSON object: every key must be consumed, types and ranges checked.
class ObjReader {
 public:
  ObjReader(const json& j, std::string where, std::string path)
      : j_(j), where_(std::move(where)), path_(std::move(path)) {
    if (!j_.is_object()) Fail(path_.empty() ? "/" : path_, "must be an object");
  }
  [[noreturn]] void Fail(const std::string& path, const std::string& what) const {
    throw std::runtime_error(where_ + ": " + path + ": " + what);
  }
  std::string Path(const std::string& key) const { return path_ + "/" + key; }
  bool Has(const std::string& key) const { return j_.contains(key); }
  const json* Get(const std::string& key) {
    used_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  void Number(const std::string& key, double& out, double lo, double hi, bool lo_open = false) {
    const json* v = Get(key);
    if (!v) return;
    if (!v->is_number()) Fail(Path(key), "must be a number");
    const double x = v->get<double>();
    if (!std::isfinite(x)) Fail(Path(key), "must be finite");
    if (lo_open ? !(x > lo) : !(x >= lo)) {
      std::ostringstream os;
      os << "must be " << (lo_open ? "> " : ">= ") << lo << " (got " << x << ")";
      Fail(Path(key), os.str());
    }
    if (!(x <= hi)) {
      std::ostringstream os;
      os << "must be <= " << hi << " (got " << x << ")";
      Fail(Path(key), os.str());
    }
    out = x;
  }
  void Int(const std::string& key, int& out, int lo, int hi) {
    const json* v = Get(key);
    if (!v) return;
    if (!v->is_number_integer()) Fail(Path(key), "must be an integer");
    const long long x = v->get<long long>();
    if (x < lo || x > hi) {
      Fail(Path(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                          "] (got " + std::to_string(x) + ")");
    }
    out = static_cast<int>(x);
  }
  void UInt64(const std::string& key, std::uint64_t& out) {
    const json* v = Get(key);
    if (!v) return;
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<long long>() >= 0)) {
      Fail(Path(key), "must be a non-negative integer");
    }
    out = v->get<std::uint64_t>();
  }
  void Bool(const std::string& key, bool& out) {
    const json* v = Get(key);
    if (!v) return;
    if (!v->is_boolean()) Fail(Path(key), "must be true or false");
    out = v->get<bool>();
  }
  void String(const std::string& key, std::string& out) {
    const json* v = Get(key);
    if (!v) return;
    if (!v->is_string()) Fail(Path(key), "must be a string");
    out = v->get<std::string>();
  }
  // Raw object text (for the other parsers).
  void RawObject(const std::string& key, std::string& out) {
    const json* v = Get(key);
    if (!v) return;
    if (!v->is_object()) Fail(Path(key), "must be an object");
    out = v->dump();
  }
  void Finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (!used_.count(it.key())) Fail(Path(it.key()), "unknown key");
    }
  }
  const std::string& where() const { return where_; }

 private:
  const json& j_;
  std::string where_, path_;
  std::set<std::string> used_;
};

void ParseIntrinsics(ObjReader& r, const json& j, CameraIntrinsics& in) {
  ObjReader o(j, r.where(), r.Path("intrinsics"));
  o.Int("width", in.width, 1, 100000);
  o.Int("height", in.height, 1, 100000);
  o.Number("fx", in.fx, 0, 1e7, true);
  o.Number("fy", in.fy, 0, 1e7, true);
  in.cx = (in.width - 1) / 2.0;
  in.cy = (in.height - 1) / 2.0;
  o.Number("cx", in.cx, -1e7, 1e7);
  o.Number("cy", in.cy, -1e7, 1e7);
  o.Finish();
}

}  // namespace

SensorPreset ParseSensorPreset(const std::string& text, const std::string& where) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw std::runtime_error(where + ": invalid JSON: " + e.what());
  }
  SensorPreset p;
  ObjReader r(j, where, "");
  std::string description;
  r.String("description", description);
  r.String("name", p.name);
  std::string type = "ideal";
  r.String("type", type);
  if (type == "ideal") {
    p.type = SensorType::kIdeal;
  } else if (type == "structured_light") {
    p.type = SensorType::kStructuredLight;
  } else if (type == "tof") {
    p.type = SensorType::kTimeOfFlight;
  } else if (type == "stereo") {
    p.type = SensorType::kStereo;
  } else {
    r.Fail("/type", "must be one of ideal, structured_light, tof, stereo (got '" + type + "')");
  }
  if (const json* v = r.Get("intrinsics")) {
    CameraIntrinsics in;
    ParseIntrinsics(r, *v, in);
    p.intrinsics = in;
  }
  if (const json* v = r.Get("range_m")) {
    if (!v->is_array() || v->size() != 2 || !(*v)[0].is_number() || !(*v)[1].is_number()) {
      r.Fail("/range_m", "must be [min, max] in metres");
    }
    p.min_depth_m = (*v)[0].get<double>();
    p.max_depth_m = (*v)[1].get<double>();
    if (!(p.min_depth_m >= 0) || !(p.max_depth_m > p.min_depth_m) ||
        !std::isfinite(p.max_depth_m)) {
      r.Fail("/range_m", "must satisfy 0 <= min < max < inf");
    }
  }
  r.Bool("faithful", p.faithful);
  if (const json* v = r.Get("structured_light")) {
    StructuredLightParams& s = p.structured_light;
    ObjReader o(*v, where, "/structured_light");
    o.Number("baseline_m", s.baseline_m, 0, 10, true);
    o.Number("projector_margin_px", s.projector_margin_px, 0, 1e5);
    o.Number("focal_px", s.focal_px, 0, 1e7);
    o.Number("disparity_step_px", s.disparity_step_px, 0, 10, true);
    o.Number("axial_a", s.axial_a, 0, 1);
    o.Number("axial_b", s.axial_b, 0, 1);
    o.Number("axial_c", s.axial_c, 0, 100);
    o.Number("lateral_a", s.lateral_a, 0, 100);
    o.Number("lateral_b", s.lateral_b, 0, 100);
    o.Number("grazing_start_deg", s.grazing_start_deg, 0, 90);
    o.Number("grazing_end_deg", s.grazing_end_deg, 0, 90);
    if (!(s.grazing_end_deg > s.grazing_start_deg)) {
      o.Fail("/structured_light/grazing_end_deg", "must be > grazing_start_deg");
    }
    o.Number("dark_albedo_min", s.dark_albedo_min, 0, 1);
    o.Number("dark_albedo_slope", s.dark_albedo_slope, 0, 10);
    o.Number("dark_ref_m", s.dark_ref_m, 0, 100);
    o.Int("window_size", s.window_size, 1, 31);
    if (s.window_size % 2 == 0) o.Fail("/structured_light/window_size", "must be odd");
    o.Number("window_valid_ratio", s.window_valid_ratio, 1, 100);
    o.Number("window_inlier_px", s.window_inlier_px, 0, 100, true);
    o.Number("window_fill_radius2", s.window_fill_radius2, 0, 100);
    o.Number("dot_density", s.dot_density, 0, 1, true);
    o.UInt64("dot_seed", s.dot_seed);
    o.Number("disparity_noise_px", s.disparity_noise_px, 0, 10);
    o.Finish();
  }
  if (const json* v = r.Get("tof")) {
    TofParams& t = p.tof;
    ObjReader o(*v, where, "/tof");
    o.Number("modulation_hz", t.modulation_hz, 1e5, 1e10);
    o.Number("contrast", t.contrast, 0, 1, true);
    o.Number("power", t.power, 0, 1e15, true);
    o.Number("ambient_electrons", t.ambient_electrons, 0, 1e12);
    o.Number("read_noise_electrons", t.read_noise_electrons, 0, 1e9);
    o.Number("full_well_electrons", t.full_well_electrons, 0, 1e15, true);
    o.Number("amplitude_threshold", t.amplitude_threshold, 0, 1e15);
    o.Int("supersample", t.supersample, 1, 8);
    o.Bool("edge_filter", t.edge_filter);
    o.Number("edge_max_delta_m", t.edge_max_delta_m, 0, 100, true);
    o.Number("edge_noise_sigmas", t.edge_noise_sigmas, 0, 100);
    o.Bool("multipath", t.multipath);
    o.Int("multipath_grid", t.multipath_grid, 1, 64);
    o.Number("multipath_ambiguous_ratio", t.multipath_ambiguous_ratio, 0, 1e6, true);
    o.Bool("multipath_visibility", t.multipath_visibility);
    o.Finish();
  }
  if (const json* v = r.Get("stereo")) {
    StereoParams& s = p.stereo;
    ObjReader o(*v, where, "/stereo");
    o.Number("baseline_m", s.baseline_m, 0, 10, true);
    o.Number("sigma_disparity_px", s.sigma_disparity_px, 0, 100);
    o.Number("disparity_step_px", s.disparity_step_px, 0, 10);
    o.Bool("occlusion", s.occlusion);
    o.Finish();
  }
  if (const json* v = r.Get("effects")) {
    SensorEffects& e = p.effects;
    ObjReader o(*v, where, "/effects");
    o.Bool("axial_noise", e.axial_noise);
    o.Bool("lateral_noise", e.lateral_noise);
    o.Bool("quantization", e.quantization);
    o.Bool("projector_shadow", e.projector_shadow);
    o.Bool("grazing_dropout", e.grazing_dropout);
    o.Bool("dark_dropout", e.dark_dropout);
    o.Bool("window_filter", e.window_filter);
    o.Bool("disparity_noise", e.disparity_noise);
    o.Bool("tof_noise", e.tof_noise);
    o.Bool("flying_pixels", e.flying_pixels);
    o.Bool("color", e.color);
    o.Bool("distortion", e.distortion);
    o.Finish();
  }
  r.RawObject("color", p.color_json);
  r.RawObject("distortion", p.distortion_json);
  r.RawObject("stereo_matching", p.stereo_match_json);
  r.Finish();
  // Validate the sub-objects now (with their owners' parsers), so a bad value surfaces
  // at load time and names its field.
#if TESTBED_HAVE_COLOR_CAMERA
  if (!p.color_json.empty()) ParseColorCameraParams(p.color_json, where + ": /color");
#endif
#if TESTBED_HAVE_LENS
  if (!p.distortion_json.empty()) ParseDistortion(p.distortion_json, where + ": /distortion");
#endif
#if TESTBED_HAVE_STEREO_MATCHING
  if (!p.stereo_match_json.empty()) {
    ParseStereoMatchParams(p.stereo_match_json, where + ": /stereo_matching");
  }
#endif
  if (p.faithful && p.type != SensorType::kStereo) {
    r.Fail("/faithful", "only stereo presets have a faithful mode");
  }
  return p;
}

namespace {

bool LooksLikePath(const std::string& s) {
  return s.find('/') != std::string::npos ||
         (s.size() > 5 && s.compare(s.size() - 5, 5, ".json") == 0);
}

}  // namespace

SensorPreset LoadSensorPreset(const std::string& name_or_path) {
  std::filesystem::path file;
  if (LooksLikePath(name_or_path)) {
    file = name_or_path;
  } else {
    file = AssetsDir() / "sensors" / (name_or_path + ".json");
    if (name_or_path == "ideal" && !std::filesystem::exists(file)) return SensorPreset{};
  }
  std::ifstream in(file);
  if (!in) {
    std::string list;
    for (const auto& n : ListSensorPresets()) list += (list.empty() ? "" : ", ") + n;
    throw std::runtime_error(file.string() + ": cannot read sensor preset '" + name_or_path +
                             "' (available: " + list + ")");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  SensorPreset p = ParseSensorPreset(ss.str(), file.string());
  if (p.name.empty() || LooksLikePath(name_or_path) == false) {
    if (p.name.empty()) p.name = file.stem().string();
  }
  p.source = file.string();
  return p;
}

std::vector<std::string> ListSensorPresets() {
  std::set<std::string> names{"ideal"};
  std::error_code ec;
  const std::filesystem::path dir = AssetsDir() / "sensors";
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.path().extension() == ".json") names.insert(e.path().stem().string());
  }
  return {names.begin(), names.end()};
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

double ExpectedStructuredLightSigma(const StructuredLightParams& p, double f_px, double z) {
  const double fb = f_px * p.baseline_m;
  const double ax = AxialSigmaNguyen(p, z, 0.0);
  const double dn = z * z * p.disparity_noise_px / fb;
  const double dz = z * z * p.disparity_step_px / fb;
  return std::sqrt(ax * ax + dn * dn + dz * dz / 12.0);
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
  c.min_depth = std::max(c.min_depth, preset.min_depth_m);
  c.max_depth = std::min(c.max_depth, preset.max_depth_m);
  return c;
}

CameraSpec SensorSimulator::EffectiveCamera(const CameraSpec& camera) const {
  return ApplyPresetToCamera(camera, preset_);
}

namespace sensor_internal {

Eigen::Vector3f RayDirs::Dir(const CameraSpec& cam, int u, int v) const {
#if TESTBED_HAVE_LENS
  if (table) return table->Dir(u, v);
#endif
  const CameraIntrinsics& in = cam.intrinsics;
  return {(static_cast<float>(u) - static_cast<float>(in.cx)) / static_cast<float>(in.fx),
          (static_cast<float>(v) - static_cast<float>(in.cy)) / static_cast<float>(in.fy),
          1.0f};
}

Frame RenderWith(const Renderer& renderer, const CameraSpec& cam, const RenderOptions& o,
                 const RayDirs& dirs) {
#if TESTBED_HAVE_LENS
  if (dirs.table) return renderer.Render(cam, o, *dirs.table);
#endif
  (void)dirs;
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
#if TESTBED_HAVE_LENS
  std::shared_ptr<RayTable> table;
  if (preset_.effects.distortion && !preset_.distortion_json.empty()) {
    const Distortion d = ParseDistortion(preset_.distortion_json, preset_.name + ": /distortion");
    if (!d.IsZero()) table = std::make_shared<RayTable>(MakeRayTable(cam.intrinsics, d));
  }
  ctx.dirs.table = table.get();
#endif

  // The exact render: GT, the clean colour (albedo proxy), normals (angles, reasons).
  RenderOptions ro = options;
  ro.depth = true;
  ro.normals = true;
  const bool need_color = options.color || preset_.type != SensorType::kIdeal;
  ro.color = need_color;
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

#if TESTBED_HAVE_COLOR_CAMERA
  if (options.color && preset_.effects.color && !preset_.color_json.empty() &&
      !out.frame.image.color.empty()) {
    const ColorCameraParams cp =
        ParseColorCameraParams(preset_.color_json, preset_.name + ": /color");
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
#endif
  if (!options.color) out.frame.image.color.release();
  if (!options.normals) out.frame.gt.normals.release();
  if (!options.depth) out.frame.image.depth.release();
  return out;
}

}  // namespace testbed
