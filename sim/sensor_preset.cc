// Sensor presets: the strict parse of assets/sensors/*.json (keys: assets/sensors/README.md)
// into SensorPreset, sub-configs included, and the preset lookup by name (sim/sensor.h).
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/asset_paths.h"
#include "core/limits.h"
#include "sim/sensor.h"
#include "sim/sim_json.h"

namespace testbed {
namespace {

using sim_json::ReadBool;
using sim_json::ReadInt;
using sim_json::ReadNumber;

SensorType ParseSensorType(const JsonCursor& c) {
  const std::string type = c.String();
  if (type == "ideal") return SensorType::kIdeal;
  if (type == "structured_light") return SensorType::kStructuredLight;
  if (type == "tof") return SensorType::kTimeOfFlight;
  if (type == "stereo") return SensorType::kStereo;
  c.Fail("must be one of ideal, structured_light, tof, stereo, got \"" + type + "\"");
}

CameraIntrinsics ParseSensorIntrinsics(const JsonCursor& c) {
  const JsonObject o(c, {"width", "height", "fx", "fy", "cx", "cy"});
  CameraIntrinsics in;
  ReadInt(o, "width", &in.width, 1, limits::kMaxImageSide);
  ReadInt(o, "height", &in.height, 1, limits::kMaxImageSide);
  if (static_cast<long long>(in.width) * in.height > limits::kMaxImagePixels) {
    o.Required(o.Has("height") ? "height" : "width")
        .Fail("width x height must be <= " + std::to_string(limits::kMaxImagePixels) +
              " pixels (the image size limit), got " + std::to_string(in.width) + " x " +
              std::to_string(in.height));
  }
  ReadNumber(o, "fx", &in.fx, 0, 1e7, true);
  ReadNumber(o, "fy", &in.fy, 0, 1e7, true);
  in.cx = (in.width - 1) / 2.0;
  in.cy = (in.height - 1) / 2.0;
  ReadNumber(o, "cx", &in.cx, -1e7, 1e7);
  ReadNumber(o, "cy", &in.cy, -1e7, 1e7);
  return in;
}

// "range_m": [min, max] metres into p.min_depth_m, p.max_depth_m.
void ParseRange(const JsonCursor& c, SensorPreset& p) {
  const Json& v = *c.value;
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
    c.Fail("must be [min, max] in metres");
  }
  p.min_depth_m = v[0].get<double>();
  p.max_depth_m = v[1].get<double>();
  if (!(p.min_depth_m >= 0) || !(p.max_depth_m > p.min_depth_m) ||
      !std::isfinite(p.max_depth_m)) {
    c.Fail("must satisfy 0 <= min < max < inf");
  }
}

void ParseStructuredLight(const JsonCursor& c, StructuredLightParams& s) {
  const JsonObject o(
      c, {"baseline_m", "projector_margin_px", "projector_converge_m", "projector_fov_scale", "focal_px", "disparity_step_px", "axial_a",
          "axial_b", "axial_c", "lateral_a", "lateral_b", "grazing_start_deg",
          "grazing_end_deg", "axial_is_total", "ir_return_min", "ir_ref_m", "ambient_ir",
          "ir_min_contrast", "surface_tolerance_px",
          "window_size", "window_valid_ratio", "window_inlier_px", "window_fill_radius2",
          "dot_density", "dot_seed", "disparity_noise_px"});
  ReadNumber(o, "baseline_m", &s.baseline_m, 0, 10, true);
  ReadNumber(o, "projector_margin_px", &s.projector_margin_px, 0, 1e5);
  ReadNumber(o, "projector_converge_m", &s.projector_converge_m, 0, 1e3);
  ReadNumber(o, "projector_fov_scale", &s.projector_fov_scale, 0.1, 10);
  ReadNumber(o, "focal_px", &s.focal_px, 0, 1e7);
  ReadNumber(o, "disparity_step_px", &s.disparity_step_px, 0, 10, true);
  ReadNumber(o, "axial_a", &s.axial_a, 0, 1);
  ReadNumber(o, "axial_b", &s.axial_b, 0, 1);
  ReadNumber(o, "axial_c", &s.axial_c, 0, 100);
  ReadNumber(o, "lateral_a", &s.lateral_a, 0, 100);
  ReadNumber(o, "lateral_b", &s.lateral_b, 0, 100);
  ReadNumber(o, "grazing_start_deg", &s.grazing_start_deg, 0, 90);
  ReadNumber(o, "grazing_end_deg", &s.grazing_end_deg, 0, 90);
  if (!(s.grazing_end_deg > s.grazing_start_deg)) {
    throw JsonError(c.source, c.path + "/grazing_end_deg", "must be > grazing_start_deg");
  }
  ReadBool(o, "axial_is_total", &s.axial_is_total);
  ReadNumber(o, "ir_return_min", &s.ir_return_min, 0, 1);
  ReadNumber(o, "ir_ref_m", &s.ir_ref_m, 0, 100, true);
  ReadNumber(o, "ambient_ir", &s.ambient_ir, 0, 1e6);
  ReadNumber(o, "ir_min_contrast", &s.ir_min_contrast, 0, 1e6);
  ReadNumber(o, "surface_tolerance_px", &s.surface_tolerance_px, 0, 1e3);
  ReadInt(o, "window_size", &s.window_size, 1, 31);
  if (s.window_size % 2 == 0) throw JsonError(c.source, c.path + "/window_size", "must be odd");
  ReadNumber(o, "window_valid_ratio", &s.window_valid_ratio, 1, 100);
  ReadNumber(o, "window_inlier_px", &s.window_inlier_px, 0, 100, true);
  ReadNumber(o, "window_fill_radius2", &s.window_fill_radius2, 0, 100);
  ReadNumber(o, "dot_density", &s.dot_density, 0, 1, true);
  sim_json::ReadUInt64(o, "dot_seed", &s.dot_seed);
  ReadNumber(o, "disparity_noise_px", &s.disparity_noise_px, 0, 10);
}

void ParseTof(const JsonCursor& c, TofParams& t) {
  const JsonObject o(
      c, {"modulation_hz", "contrast", "power", "ambient_electrons", "read_noise_electrons",
          "full_well_electrons", "amplitude_threshold", "supersample", "edge_filter",
          "edge_max_delta_m", "edge_noise_sigmas", "multipath", "multipath_grid",
          "multipath_ambiguous_ratio", "multipath_visibility", "multipath_near_levels"});
  ReadNumber(o, "modulation_hz", &t.modulation_hz, 1e5, 1e10);
  ReadNumber(o, "contrast", &t.contrast, 0, 1, true);
  ReadNumber(o, "power", &t.power, 0, 1e15, true);
  ReadNumber(o, "ambient_electrons", &t.ambient_electrons, 0, 1e12);
  ReadNumber(o, "read_noise_electrons", &t.read_noise_electrons, 0, 1e9);
  ReadNumber(o, "full_well_electrons", &t.full_well_electrons, 0, 1e15, true);
  ReadNumber(o, "amplitude_threshold", &t.amplitude_threshold, 0, 1e15);
  ReadInt(o, "supersample", &t.supersample, 1, 8);
  ReadBool(o, "edge_filter", &t.edge_filter);
  ReadNumber(o, "edge_max_delta_m", &t.edge_max_delta_m, 0, 100, true);
  ReadNumber(o, "edge_noise_sigmas", &t.edge_noise_sigmas, 0, 100);
  ReadBool(o, "multipath", &t.multipath);
  ReadInt(o, "multipath_grid", &t.multipath_grid, 1, 64);
  ReadNumber(o, "multipath_ambiguous_ratio", &t.multipath_ambiguous_ratio, 0, 1e6, true);
  ReadBool(o, "multipath_visibility", &t.multipath_visibility);
  ReadInt(o, "multipath_near_levels", &t.multipath_near_levels, 0, 6);
}

void ParseStereo(const JsonCursor& c, StereoParams& s) {
  const JsonObject o(c, {"baseline_m", "sigma_disparity_px", "disparity_step_px", "occlusion"});
  ReadNumber(o, "baseline_m", &s.baseline_m, 0, 10, true);
  ReadNumber(o, "sigma_disparity_px", &s.sigma_disparity_px, 0, 100);
  ReadNumber(o, "disparity_step_px", &s.disparity_step_px, 0, 10);
  ReadBool(o, "occlusion", &s.occlusion);
}

void ParseEffects(const JsonCursor& c, SensorEffects& e) {
  const JsonObject o(c, {"axial_noise", "lateral_noise", "quantization", "projector_shadow",
                         "grazing_dropout", "dark_dropout", "window_filter", "disparity_noise",
                         "tof_noise", "flying_pixels", "color", "distortion"});
  ReadBool(o, "axial_noise", &e.axial_noise);
  ReadBool(o, "lateral_noise", &e.lateral_noise);
  ReadBool(o, "quantization", &e.quantization);
  ReadBool(o, "projector_shadow", &e.projector_shadow);
  ReadBool(o, "grazing_dropout", &e.grazing_dropout);
  ReadBool(o, "dark_dropout", &e.dark_dropout);
  ReadBool(o, "window_filter", &e.window_filter);
  ReadBool(o, "disparity_noise", &e.disparity_noise);
  ReadBool(o, "tof_noise", &e.tof_noise);
  ReadBool(o, "flying_pixels", &e.flying_pixels);
  ReadBool(o, "color", &e.color);
  ReadBool(o, "distortion", &e.distortion);
}

// "color_mode" and "photoreal" (sim/renderer.h PhotorealOptions).
void ParseColorMode(const JsonObject& root, SensorPreset& p) {
  if (const auto v = root.Optional("color_mode")) {
    const std::string m = v->String();
    if (m != "fast" && m != "photoreal") {
      v->Fail("must be \"fast\" or \"photoreal\", got \"" + m + "\"");
    }
    p.photoreal = m == "photoreal";
  }
  const auto c = root.Optional("photoreal");
  if (!c) return;
  const JsonObject o(*c, {"spp", "max_bounces", "denoise", "seed", "material_seed",
                          "environment", "environment_scale", "light_size_m"});
  PhotorealOptions& q = p.photoreal_options;
  ReadInt(o, "spp", &q.spp, 1, 4096);
  ReadInt(o, "max_bounces", &q.max_bounces, 0, 64);
  ReadBool(o, "denoise", &q.denoise);
  sim_json::ReadUInt64(o, "seed", &q.seed);
  sim_json::ReadUInt64(o, "material_seed", &q.material_seed);
  if (const auto e = o.Optional("environment")) {
    const std::string k = e->String();
    if (k == "sky") {
      q.environment = PhotorealOptions::Environment::kSky;
    } else if (k == "studio") {
      q.environment = PhotorealOptions::Environment::kStudio;
    } else if (k == "uniform") {
      q.environment = PhotorealOptions::Environment::kUniform;
    } else {
      e->Fail("must be one of sky, studio, uniform, got \"" + k + "\"");
    }
  }
  ReadNumber(o, "environment_scale", &q.environment_scale, 0, 1e6);
  ReadNumber(o, "light_size_m", &q.light_size_m, 0, 100);
}

// The colour camera, lens and stereo matcher objects, each parsed once by its owner.
void ParseSubConfigs(const JsonObject& root, SensorPreset& p) {
  if (const auto c = root.Optional("color")) {
    p.color = ParseColorCameraParams(*c);
  }
  if (const auto c = root.Optional("distortion")) p.distortion = ParseDistortion(*c);
  if (const auto c = root.Optional("stereo_matching")) {
    p.stereo_matching = ParseStereoMatchParams(*c);
  }
}

bool LooksLikePath(const std::string& s) {
  return s.find('/') != std::string::npos ||
         (s.size() > 5 && s.compare(s.size() - 5, 5, ".json") == 0);
}

}  // namespace

SensorPreset ParseSensorPreset(const std::string& text, const std::string& where) {
  const Json j = ParseJsonText(text, where);
  const JsonCursor c{&j, where, ""};
  const JsonObject root(c, {"description", "name", "type", "intrinsics", "range_m", "faithful",
                            "structured_light", "tof", "stereo", "effects", "color",
                            "distortion", "stereo_matching", "color_mode", "photoreal"});
  SensorPreset p;
  if (const auto v = root.Optional("description")) v->String();
  sim_json::ReadString(root, "name", &p.name);
  if (const auto v = root.Optional("type")) p.type = ParseSensorType(*v);
  if (const auto v = root.Optional("intrinsics")) p.intrinsics = ParseSensorIntrinsics(*v);
  if (const auto v = root.Optional("range_m")) ParseRange(*v, p);
  ReadBool(root, "faithful", &p.faithful);
  if (const auto v = root.Optional("structured_light")) ParseStructuredLight(*v, p.structured_light);
  if (const auto v = root.Optional("tof")) ParseTof(*v, p.tof);
  if (const auto v = root.Optional("stereo")) ParseStereo(*v, p.stereo);
  if (const auto v = root.Optional("effects")) ParseEffects(*v, p.effects);
  ParseSubConfigs(root, p);
  ParseColorMode(root, p);
  if (p.faithful && p.type != SensorType::kStereo) {
    root.Required("faithful").Fail("only stereo presets have a faithful mode");
  }
  return p;
}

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
  if (p.name.empty()) p.name = file.stem().string();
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

}  // namespace testbed
