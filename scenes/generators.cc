#include "scenes/generators.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "scenes/scene_json.h"
#include "scenes/props.h"
#include "core/asset_paths.h"

namespace testbed {

using scenes_internal::Json;
using scenes_internal::JsonCursor;
using scenes_internal::JsonObject;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

std::string Num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// A number (fixed) or {"min", "max"} with min <= max.
Range ParseRange(const JsonCursor& c) {
  if (c.IsNumber()) {
    const double v = c.Double();
    return Range{v, v};
  }
  if (!c.IsObject()) c.Fail("must be a number or {\"min\": a, \"max\": b}");
  JsonObject o(c, {"min", "max"});
  Range r{o.Required("min").Double(), o.Required("max").Double()};
  if (r.min > r.max) o.Required("max").Fail("must be >= min (" + Num(r.min) + "), got " + Num(r.max));
  return r;
}

IntRange ParseIntRange(const JsonCursor& c) {
  if (c.IsNumber()) {
    const int v = c.Int();
    return IntRange{v, v};
  }
  if (!c.IsObject()) c.Fail("must be an integer or {\"min\": a, \"max\": b}");
  JsonObject o(c, {"min", "max"});
  IntRange r{o.Required("min").Int(), o.Required("max").Int()};
  if (r.min > r.max) {
    o.Required("max").Fail("must be >= min (" + std::to_string(r.min) + "), got " +
                           std::to_string(r.max));
  }
  return r;
}

// Fails at `c` (or its "min" / "max") unless lo <= range <= hi.
template <typename R, typename T>
void CheckRange(const JsonCursor& c, const R& r, T lo, T hi, bool lo_open,
                const std::string& what) {
  auto at = [&](const char* key) { return c.IsObject() ? c.Key(key) : c; };
  if (lo_open ? !(r.min > lo) : !(r.min >= lo)) {
    at("min").Fail(std::string("must be ") + (lo_open ? "> " : ">= ") + Num(lo) + what +
                   ", got " + Num(r.min));
  }
  if (!(r.max <= hi)) at("max").Fail("must be <= " + Num(hi) + what + ", got " + Num(r.max));
}

std::vector<int> ParseIds(const JsonCursor& c) {
  std::vector<int> ids;
  std::set<int> seen;
  for (std::size_t i = 0, n = c.ArraySize(); i < n; ++i) {
    const JsonCursor e = c.At(i);
    const int id = e.Int();
    if (id <= 0) e.Fail("model id must be > 0, got " + std::to_string(id));
    if (!seen.insert(id).second) e.Fail("duplicate model id " + std::to_string(id));
    ids.push_back(id);
  }
  return ids;
}

CameraPreset ParseCameraPreset(const JsonCursor& c) {
  CameraPreset cam;
  JsonObject o(c, {"sensor", "intrinsics", "distance", "elevation_deg", "azimuth_deg",
                   "look_at_jitter", "min_depth", "max_depth", "rig_sensors"});
  if (auto v = o.Optional("sensor")) {
    cam.sensor = v->String();
    if (cam.sensor.empty()) v->Fail("must not be empty");
  }
  cam.intrinsics = scenes_internal::ParseIntrinsics(o.Required("intrinsics"));
  const JsonCursor d = o.Required("distance");
  cam.view.distance = ParseRange(d);
  CheckRange(d, cam.view.distance, 0.0, 1e6, true, " metres");
  const JsonCursor e = o.Required("elevation_deg");
  cam.view.elevation_deg = ParseRange(e);
  CheckRange(e, cam.view.elevation_deg, 0.0, 90.0, true, " degrees");
  if (auto v = o.Optional("azimuth_deg")) cam.view.azimuth_deg = ParseRange(*v);
  if (auto v = o.Optional("look_at_jitter")) cam.look_at_jitter = v->NonNegativeDouble();
  if (auto v = o.Optional("min_depth")) cam.min_depth = v->NonNegativeDouble();
  if (auto v = o.Optional("max_depth")) {
    cam.max_depth = v->PositiveDouble();
    if (cam.max_depth <= cam.min_depth) {
      v->Fail("must be > min_depth (" + Num(cam.min_depth) + "), got " + Num(cam.max_depth));
    }
  } else if (cam.max_depth <= cam.min_depth) {
    o.Required("min_depth").Fail("must be < max_depth (10 by default)");
  }
  if (auto v = o.Optional("rig_sensors")) {
    if (o.Has("sensor")) {
      o.Required("sensor").Fail("not allowed with \"rig_sensors\" (each rig sensor names its own)");
    }
    std::set<std::string> names;
    for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
      const JsonCursor e = v->At(i);
      JsonObject so(e, {"name", "sensor", "intrinsics", "cam_from_rig", "min_depth", "max_depth"});
      RigSensorPreset rs;
      const JsonCursor nm = so.Required("name");
      rs.name = nm.String();
      if (rs.name.empty() || !std::all_of(rs.name.begin(), rs.name.end(), [](char ch) {
            return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_';
          })) {
        nm.Fail("must be a non-empty name of [a-z0-9_] (it names the BOP split test_NAME), got \"" +
                rs.name + "\"");
      }
      if (!names.insert(rs.name).second) nm.Fail("duplicate rig sensor name \"" + rs.name + "\"");
      if (auto w = so.Optional("sensor")) {
        rs.sensor = w->String();
        if (rs.sensor.empty()) w->Fail("must not be empty");
      }
      rs.intrinsics = cam.intrinsics;
      if (auto w = so.Optional("intrinsics")) rs.intrinsics = scenes_internal::ParseIntrinsics(*w);
      if (auto w = so.Optional("cam_from_rig")) rs.cam_from_rig = scenes_internal::ParsePose(*w, false);
      rs.min_depth = cam.min_depth;
      rs.max_depth = cam.max_depth;
      if (auto w = so.Optional("min_depth")) rs.min_depth = w->NonNegativeDouble();
      if (auto w = so.Optional("max_depth")) rs.max_depth = w->PositiveDouble();
      if (rs.max_depth <= rs.min_depth) {
        (so.Has("max_depth") ? so.Required("max_depth") : e)
            .Fail("max_depth (" + Num(rs.max_depth) + ") must be > min_depth (" +
                  Num(rs.min_depth) + ")");
      }
      cam.rig_sensors.push_back(rs);
    }
    if (cam.rig_sensors.empty()) v->Fail("must list at least one sensor");
  }
  return cam;
}

RigPreset ParseRig(const JsonCursor& c) {
  RigPreset r;
  if (!c.IsObject()) c.Fail("must be an object {\"type\": ...}");
  const JsonCursor t = c.Key("type");
  r.name = t.String();
  if (r.name == "look_at_random") {
    r.type = RigPreset::Type::kLookAtRandom;
    JsonObject o(c, {"type"});
  } else if (r.name == "quarter_sphere") {
    r.type = RigPreset::Type::kQuarterSphere;
    JsonObject o(c, {"type", "distance", "views_per_row", "azimuth_deg", "elevation_deg",
                     "front_azimuth_deg"});
    QuarterSphereOptions& q = r.quarter_sphere;
    if (auto v = o.Optional("distance")) q.distance = v->PositiveDouble();
    if (auto v = o.Optional("views_per_row")) {
      q.views_per_row.clear();
      for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
        const int k = v->At(i).Int();
        if (k < 1) v->At(i).Fail("must be >= 1, got " + std::to_string(k));
        q.views_per_row.push_back(k);
      }
      if (q.views_per_row.empty()) v->Fail("must list at least one row");
    }
    if (auto v = o.Optional("azimuth_deg")) {
      const Range a = ParseRange(*v);
      CheckRange(*v, a, -360.0, 360.0, false, " degrees");
      q.azimuth_min_deg = a.min;
      q.azimuth_max_deg = a.max;
    }
    if (auto v = o.Optional("elevation_deg")) {
      const Range e = ParseRange(*v);
      CheckRange(*v, e, -89.0, 89.0, false, " degrees");
      q.elevation_min_deg = e.min;
      q.elevation_max_deg = e.max;
    }
    if (auto v = o.Optional("front_azimuth_deg")) r.front_azimuth_deg = ParseRange(*v);
  } else if (r.name == "view_sphere") {
    r.type = RigPreset::Type::kViewSphere;
    JsonObject o(c, {"type", "views", "distance", "hemisphere"});
    if (auto v = o.Optional("views")) {
      r.view_sphere_views = v->Int();
      if (r.view_sphere_views < 1) v->Fail("must be >= 1, got " + std::to_string(r.view_sphere_views));
    }
    if (auto v = o.Optional("distance")) r.view_sphere_distance = v->PositiveDouble();
    if (auto v = o.Optional("hemisphere")) r.view_sphere_hemisphere = v->Bool();
  } else if (r.name == "turntable") {
    r.type = RigPreset::Type::kTurntable;
    JsonObject o(c, {"type", "views", "distance", "elevation_deg", "start_azimuth_deg"});
    TurntableOptions& tt = r.turntable;
    if (auto v = o.Optional("views")) {
      tt.views = v->Int();
      if (tt.views < 1) v->Fail("must be >= 1, got " + std::to_string(tt.views));
    }
    if (auto v = o.Optional("distance")) tt.distance = v->PositiveDouble();
    if (auto v = o.Optional("elevation_deg")) {
      tt.elevation_deg = v->Double();
      if (!(tt.elevation_deg > -90 && tt.elevation_deg < 90)) v->Fail("must be in (-90, 90) degrees");
    }
    if (auto v = o.Optional("start_azimuth_deg")) r.start_azimuth_deg = ParseRange(*v);
  } else if (r.name == "trajectory") {
    r.type = RigPreset::Type::kTrajectory;
    JsonObject o(c, {"type", "frames", "keyframes", "distance", "elevation_deg",
                     "azimuth_sweep_deg", "target_jitter"});
    TrajectoryOptions& tr = r.trajectory;
    if (auto v = o.Optional("frames")) {
      tr.frames = v->Int();
      if (tr.frames < 2) v->Fail("must be >= 2, got " + std::to_string(tr.frames));
    }
    if (auto v = o.Optional("keyframes")) {
      tr.keyframes = v->Int();
      if (tr.keyframes < 2) v->Fail("must be >= 2, got " + std::to_string(tr.keyframes));
    }
    if (auto v = o.Optional("distance")) {
      const Range d = ParseRange(*v);
      CheckRange(*v, d, 0.0, 1e6, true, " metres");
      tr.distance_min = d.min;
      tr.distance_max = d.max;
    }
    if (auto v = o.Optional("elevation_deg")) {
      const Range e = ParseRange(*v);
      CheckRange(*v, e, 0.0, 89.999, true, " degrees");
      tr.elevation_min_deg = e.min;
      tr.elevation_max_deg = e.max;
    }
    if (auto v = o.Optional("azimuth_sweep_deg")) tr.azimuth_sweep_deg = v->Double();
    if (auto v = o.Optional("target_jitter")) tr.target_jitter = v->NonNegativeDouble();
  } else if (r.name == "shopfloor") {
    r.type = RigPreset::Type::kShopFloor;
    JsonObject o(c, {"type", "cameras", "size_x", "size_y", "mount_height", "table_height", "frames"});
    ShopFloorOptions& sf = r.shopfloor;
    if (auto v = o.Optional("frames")) {
      r.shopfloor_frames = v->Int();
      if (r.shopfloor_frames < 1 || r.shopfloor_frames > 10000) {
        v->Fail("must be in [1, 10000], got " + std::to_string(r.shopfloor_frames));
      }
    }
    if (auto v = o.Optional("cameras")) {
      sf.cameras = v->Int();
      if (sf.cameras < 1) v->Fail("must be >= 1, got " + std::to_string(sf.cameras));
    }
    if (auto v = o.Optional("size_x")) sf.size_x = v->PositiveDouble();
    if (auto v = o.Optional("size_y")) sf.size_y = v->PositiveDouble();
    if (auto v = o.Optional("mount_height")) sf.mount_height = v->PositiveDouble();
    if (auto v = o.Optional("table_height")) sf.table_height = v->NonNegativeDouble();
  } else {
    t.Fail("unknown rig \"" + r.name +
           "\" (known: look_at_random, quarter_sphere, view_sphere, turntable, trajectory, shopfloor)");
  }
  return r;
}

// Rectangle-axis projections for the separating axis test.
void Project(const Footprint& f, const Eigen::Vector2d& axis, double* lo, double* hi) {
  *lo = *hi = f.corners[0].dot(axis);
  for (int i = 1; i < 4; ++i) {
    const double p = f.corners[i].dot(axis);
    *lo = std::min(*lo, p);
    *hi = std::max(*hi, p);
  }
}

bool Separated(const Footprint& a, const Footprint& b, const Footprint& edges_of) {
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d e = edges_of.corners[(i + 1) % 4] - edges_of.corners[i];
    if (e.norm() < 1e-15) continue;
    const Eigen::Vector2d axis(-e.y(), e.x());
    double alo, ahi, blo, bhi;
    Project(a, axis.normalized(), &alo, &ahi);
    Project(b, axis.normalized(), &blo, &bhi);
    if (ahi <= blo || bhi <= alo) return true;
  }
  return false;
}

bool InsideArea(const Footprint& f, double half_x, double half_y) {
  for (const Eigen::Vector2d& p : f.corners) {
    if (std::abs(p.x()) > half_x || std::abs(p.y()) > half_y) return false;
  }
  return true;
}

// Partial Fisher-Yates: the first n of `ids` in random order.
std::vector<int> Choose(std::vector<int> ids, int n, RandomStream& rng) {
  n = std::min<int>(n, static_cast<int>(ids.size()));
  for (int i = 0; i < n; ++i) {
    const int j = rng.UniformInt(i, static_cast<int>(ids.size()) - 1);
    std::swap(ids[i], ids[j]);
  }
  ids.resize(n);
  return ids;
}

// Paper 004's person: a straight walk along x past the table (on the side drawn), at
// `speed`, one key per time step; the gait phase model follows the distance walked.
ObjectInstance WalkingPerson(const ScenePreset& preset, int frames, RandomStream& rng) {
  const PersonOptions& o = preset.person;
  const ShopFloorOptions& sf = preset.rig.shopfloor;
  const double feet_z = preset.floor.enabled ? preset.floor.z : -sf.table_height;
  const double half_x = 0.5 * sf.size_x - 0.4, half_y = 0.5 * sf.size_y - 0.4;
  const double side = rng.Uniform(0, 1) < 0.5 ? -1.0 : 1.0;
  const double y_min = std::min(half_y, 0.5 * preset.support.size_y + o.clearance + 0.25);
  const double y = side * rng.Uniform(y_min, std::max(y_min, half_y));
  const double dir = rng.Uniform(0, 1) < 0.5 ? -1.0 : 1.0;
  const double walk = o.speed * o.frame_interval_s * (frames - 1);
  // Start so that the whole walk stays on the floor when it fits.
  const double span = std::max(0.0, 2 * half_x - walk);
  const double x0 = -dir * half_x + dir * rng.Uniform(0, span);
  const double phase0 = rng.Uniform(0, 1);
  ObjectInstance person;
  person.is_target = false;
  for (int f = 0; f < frames; ++f) {
    const double dist = o.speed * o.frame_interval_s * f;
    InstanceKey key;
    const double phase = phase0 + dist / o.stride;
    key.obj_id = kFirstPersonPropId +
                 static_cast<int>(std::floor((phase - std::floor(phase)) * kPersonPhases)) % kPersonPhases;
    key.world_from_obj.linear() =
        Eigen::AngleAxisd(dir > 0 ? 0.0 : M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    key.world_from_obj.translation() = Eigen::Vector3d(std::clamp(x0 + dir * dist, -half_x, half_x), y, feet_z);
    person.track.push_back(key);
  }
  person.obj_id = person.track[0].obj_id;
  person.world_from_obj = person.track[0].world_from_obj;
  if (frames == 1) person.track.clear();  // a single step: a static instance
  return person;
}

}  // namespace

// ---------------------------------------------------------------------------- presets

ScenePreset ParsePreset(const std::string& json_text, const std::string& source_name) {
  const Json j = scenes_internal::ParseJsonText(json_text, source_name);
  const JsonCursor root{&j, source_name, ""};
  JsonObject o(root, {"name", "description", "generator", "objects", "num_objects",
                      "distractors", "num_distractors", "support", "placement_area",
                      "min_gap", "yaw_deg", "max_tries", "background", "lights", "ambient",
                      "shadows", "camera", "frames_per_scene", "placement", "bin",
                      "physics", "support_textures", "visib_fract", "visib_attempts",
                      "rig", "person", "floor", "places", "always_objects", "absent_objects",
                      "duplicates"});
  ScenePreset p;
  p.source = source_name;
  {
    const JsonCursor n = o.Required("name");
    p.name = n.String();
    if (p.name.empty()) n.Fail("must not be empty");
  }
  if (auto v = o.Optional("description")) p.description = v->String();
  {
    const JsonCursor g = o.Required("generator");
    p.generator = g.String();
    if (p.generator != "tabletop" && p.generator != "places") {
      g.Fail("unknown generator \"" + p.generator + "\" (known: tabletop, places)");
    }
  }
  const JsonCursor objects = o.Required("objects");
  p.objects = ParseIds(objects);
  if (p.objects.empty()) objects.Fail("must list at least one model id");
  // Subsets of "objects": each id listed there, the two lists disjoint.
  auto parse_subset = [&](const char* key, const std::vector<int>& other, const char* other_key) {
    std::vector<int> ids;
    if (auto v = o.Optional(key)) {
      ids = ParseIds(*v);
      for (std::size_t i = 0; i < ids.size(); ++i) {
        if (!std::count(p.objects.begin(), p.objects.end(), ids[i])) {
          v->At(i).Fail("model id " + std::to_string(ids[i]) + " is not listed in /objects");
        }
        if (std::count(other.begin(), other.end(), ids[i])) {
          v->At(i).Fail("model id " + std::to_string(ids[i]) + " is also listed in /" + other_key);
        }
      }
    }
    return ids;
  };
  p.always_objects = parse_subset("always_objects", {}, "");
  p.absent_objects = parse_subset("absent_objects", p.always_objects, "always_objects");
  {
    const JsonCursor n = o.Required("num_objects");
    p.num_objects = ParseIntRange(n);
    const int placeable = static_cast<int>(p.objects.size() - p.absent_objects.size());
    CheckRange(n, p.num_objects, 0, placeable,
               false, p.absent_objects.empty() ? " (the number of listed objects)"
                                               : " (the number of listed objects not in /absent_objects)");
    const int always = static_cast<int>(p.always_objects.size());
    if (p.num_objects.min < always) {
      (n.IsObject() ? n.Key("min") : n)
          .Fail("must be >= " + std::to_string(always) + " (the number of /always_objects), got " +
                std::to_string(p.num_objects.min));
    }
  }
  if (auto v = o.Optional("duplicates")) {
    p.duplicates = ParseIntRange(*v);
    CheckRange(*v, p.duplicates, 0, 64, false, "");
  }
  if (auto v = o.Optional("distractors")) {
    p.distractors = ParseIds(*v);
    for (std::size_t i = 0; i < p.distractors.size(); ++i) {
      if (std::count(p.objects.begin(), p.objects.end(), p.distractors[i])) {
        v->At(i).Fail("model id " + std::to_string(p.distractors[i]) +
                      " is also listed in /objects");
      }
    }
  }
  if (auto v = o.Optional("num_distractors")) {
    p.num_distractors = ParseIntRange(*v);
    CheckRange(*v, p.num_distractors, 0, static_cast<int>(p.distractors.size()), false,
               " (the number of listed distractors)");
  }
  if (auto v = o.Optional("support")) p.support = scenes_internal::ParseSupport(*v);
  p.placement_size_x = p.support.size_x;
  p.placement_size_y = p.support.size_y;
  if (auto v = o.Optional("placement_area")) {
    JsonObject a(*v, {"size_x", "size_y"});
    const JsonCursor sx = a.Required("size_x"), sy = a.Required("size_y");
    p.placement_size_x = sx.PositiveDouble();
    p.placement_size_y = sy.PositiveDouble();
    if (p.support.enabled && p.placement_size_x > p.support.size_x) {
      sx.Fail("must be <= support size_x (" + Num(p.support.size_x) + "), got " +
              Num(p.placement_size_x));
    }
    if (p.support.enabled && p.placement_size_y > p.support.size_y) {
      sy.Fail("must be <= support size_y (" + Num(p.support.size_y) + "), got " +
              Num(p.placement_size_y));
    }
  }
  if (auto v = o.Optional("min_gap")) p.min_gap = v->NonNegativeDouble();
  if (auto v = o.Optional("yaw_deg")) p.yaw_deg = ParseRange(*v);
  if (auto v = o.Optional("max_tries")) {
    p.max_tries = v->Int();
    if (p.max_tries <= 0) v->Fail("must be > 0, got " + std::to_string(p.max_tries));
  }
  if (auto v = o.Optional("background")) {
    if (v->IsArray()) {
      p.background_min = p.background_max = v->Color();
    } else {
      JsonObject b(*v, {"min", "max"});
      p.background_min = b.Required("min").Color();
      p.background_max = b.Required("max").Color();
      for (int i = 0; i < 3; ++i) {
        if (p.background_min[i] > p.background_max[i]) {
          b.Required("max").At(i).Fail("must be >= min");
        }
      }
    }
  }
  if (auto v = o.Optional("lights")) {
    if (v->IsArray()) {
      p.random_lights = false;
      p.lights.clear();
      for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
        p.lights.push_back(scenes_internal::ParseLight(v->At(i)));
      }
    } else {
      p.random_lights = true;
      JsonObject l(*v, {"count", "elevation_deg", "azimuth_deg", "intensity"});
      LightRandomization& r = p.light_randomization;
      if (auto c = l.Optional("count")) {
        r.count = ParseIntRange(*c);
        CheckRange(*c, r.count, 0, 16, false, "");
      }
      if (auto c = l.Optional("elevation_deg")) {
        r.elevation_deg = ParseRange(*c);
        CheckRange(*c, r.elevation_deg, 0.0, 90.0, true, " degrees");
      }
      if (auto c = l.Optional("azimuth_deg")) r.azimuth_deg = ParseRange(*c);
      if (auto c = l.Optional("intensity")) {
        r.intensity = ParseRange(*c);
        CheckRange(*c, r.intensity, 0.0, 1e6, false, "");
      }
    }
  }
  if (auto v = o.Optional("ambient")) {
    p.ambient = ParseRange(*v);
    CheckRange(*v, p.ambient, 0.0, 1e6, false, "");
  }
  if (auto v = o.Optional("shadows")) p.shadows = v->Bool();
  p.camera = ParseCameraPreset(o.Required("camera"));
  if (auto v = o.Optional("frames_per_scene")) {
    p.frames_per_scene = v->Int();
    if (p.frames_per_scene < 1) v->Fail("must be >= 1, got " + std::to_string(p.frames_per_scene));
  }
  if (auto v = o.Optional("placement")) {
    const std::string m = v->String();
    if (m == "drop") p.drop = true;
    else if (m != "upright") v->Fail("must be \"upright\" or \"drop\", got \"" + m + "\"");
  }
  if (auto v = o.Optional("bin")) {
    if (!p.drop) v->Fail("needs \"placement\": \"drop\"");
    JsonObject b(*v, {"size_x", "size_y", "height", "wall_thickness", "visible", "color"});
    p.physics.bin = true;
    if (auto w = b.Optional("visible")) p.bin_visible = w->Bool();
    if (auto w = b.Optional("color")) p.bin_color = w->Color();
    p.physics.bin_size_x = b.Required("size_x").PositiveDouble();
    p.physics.bin_size_y = b.Required("size_y").PositiveDouble();
    p.physics.bin_height = b.Required("height").PositiveDouble();
    if (auto w = b.Optional("wall_thickness")) p.physics.bin_wall_thickness = w->PositiveDouble();
    if (p.support.enabled && (p.physics.bin_size_x > p.support.size_x ||
                              p.physics.bin_size_y > p.support.size_y)) {
      v->Fail("bin must fit on the support (" + Num(p.support.size_x) + " x " +
              Num(p.support.size_y) + " m)");
    }
    p.placement_size_x = p.physics.bin_size_x;
    p.placement_size_y = p.physics.bin_size_y;
  }
  if (auto v = o.Optional("physics")) {
    if (!p.drop) v->Fail("needs \"placement\": \"drop\"");
    JsonObject ph(*v, {"steps", "time_step", "max_time_s", "friction", "restitution", "drop_gap"});
    SettleOptions& so = p.physics;
    if (auto w = ph.Optional("steps")) {
      so.steps = w->Int();
      if (so.steps < 1) w->Fail("must be >= 1, got " + std::to_string(so.steps));
    }
    if (auto w = ph.Optional("time_step")) {
      so.time_step = w->PositiveDouble();
      if (so.time_step > 0.1) w->Fail("must be <= 0.1 s, got " + Num(so.time_step));
    }
    if (auto w = ph.Optional("max_time_s")) so.max_time_s = w->PositiveDouble();
    if (auto w = ph.Optional("friction")) so.friction = w->NonNegativeDouble();
    if (auto w = ph.Optional("restitution")) {
      so.restitution = w->NonNegativeDouble();
      if (so.restitution > 1) w->Fail("must be <= 1, got " + Num(so.restitution));
    }
    if (auto w = ph.Optional("drop_gap")) so.drop_gap = w->NonNegativeDouble();
  }
  if (auto v = o.Optional("support_textures")) {
    for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
      const std::string t = v->At(i).String();
      if (t.empty()) v->At(i).Fail("must not be empty");
      p.support_textures.push_back(t);
    }
    if (p.support_textures.empty()) v->Fail("must list at least one texture");
  }
  if (auto v = o.Optional("visib_fract")) {
    p.target_visib = true;
    p.visib_fract = ParseRange(*v);
    CheckRange(*v, p.visib_fract, 0.0, 1.0, false, "");
  }
  if (auto v = o.Optional("visib_attempts")) {
    p.visib_attempts = v->Int();
    if (p.visib_attempts < 1) v->Fail("must be >= 1, got " + std::to_string(p.visib_attempts));
  }
  if (auto v = o.Optional("person")) {
    JsonObject po(*v, {"height", "speed", "frame_interval_s", "stride", "clearance"});
    PersonOptions& pe = p.person;
    pe.enabled = true;
    if (auto w = po.Optional("height")) {
      pe.height = w->PositiveDouble();
      if (pe.height > 2.5) w->Fail("must be <= 2.5 m, got " + Num(pe.height));
    }
    if (auto w = po.Optional("speed")) pe.speed = w->NonNegativeDouble();
    if (auto w = po.Optional("frame_interval_s")) pe.frame_interval_s = w->PositiveDouble();
    if (auto w = po.Optional("stride")) pe.stride = w->PositiveDouble();
    if (auto w = po.Optional("clearance")) pe.clearance = w->NonNegativeDouble();
  }
  if (auto v = o.Optional("floor")) {
    JsonObject fo(*v, {"z", "size_x", "size_y", "color"});
    FloorOptions& f = p.floor;
    f.enabled = true;
    if (auto w = fo.Optional("z")) {
      f.z = w->Double();
      if (!(f.z < 0)) w->Fail("must be < 0 (below the table top), got " + Num(f.z));
    }
    if (auto w = fo.Optional("size_x")) f.size_x = w->PositiveDouble();
    if (auto w = fo.Optional("size_y")) f.size_y = w->PositiveDouble();
    if (auto w = fo.Optional("color")) f.color = w->Color();
  }
  if (auto v = o.Optional("places")) {
    if (p.generator != "places") v->Fail("only with \"generator\": \"places\"");
    JsonObject po(*v, {"length", "width", "height", "places", "views_per_place", "distance",
                       "angle_deg", "offset", "poster_width", "poster_height", "poster_centre_z",
                       "doors", "cabinets", "layout_seed", "wall_color"});
    PlacesOptions& pl = p.places;
    if (auto w = po.Optional("length")) pl.length = w->PositiveDouble();
    if (auto w = po.Optional("width")) {
      pl.width = w->PositiveDouble();
      if (pl.width < 1.0) w->Fail("must be >= 1 m (room for the camera), got " + Num(pl.width));
    }
    if (auto w = po.Optional("height")) {
      pl.height = w->PositiveDouble();
      if (pl.height < 2.2) w->Fail("must be >= 2.2 m (doors are 2.15 m), got " + Num(pl.height));
    }
    if (auto w = po.Optional("places")) {
      pl.places = w->Int();
      if (pl.places < 1 || pl.places > kMaxPlaces) {
        w->Fail("must be in [1, " + std::to_string(kMaxPlaces) + "], got " + std::to_string(pl.places));
      }
    }
    if (auto w = po.Optional("views_per_place")) {
      pl.views_per_place = w->Int();
      if (pl.views_per_place < 1) w->Fail("must be >= 1, got " + std::to_string(pl.views_per_place));
    }
    if (auto w = po.Optional("distance")) {
      pl.distance = ParseRange(*w);
      CheckRange(*w, pl.distance, 0.0, 10.0, true, " metres");
    }
    if (auto w = po.Optional("angle_deg")) {
      pl.angle_deg = ParseRange(*w);
      CheckRange(*w, pl.angle_deg, -80.0, 80.0, false, " degrees");
    }
    if (auto w = po.Optional("offset")) pl.offset = w->NonNegativeDouble();
    if (auto w = po.Optional("poster_width")) pl.poster_width = w->PositiveDouble();
    if (auto w = po.Optional("poster_height")) pl.poster_height = w->PositiveDouble();
    if (auto w = po.Optional("poster_centre_z")) pl.poster_centre_z = w->PositiveDouble();
    if (auto w = po.Optional("doors")) {
      pl.doors = w->Int();
      if (pl.doors < 0 || pl.doors > 20) w->Fail("must be in [0, 20], got " + std::to_string(pl.doors));
    }
    if (auto w = po.Optional("cabinets")) {
      pl.cabinets = w->Int();
      if (pl.cabinets < 0 || pl.cabinets > 20) w->Fail("must be in [0, 20], got " + std::to_string(pl.cabinets));
    }
    if (auto w = po.Optional("layout_seed")) {
      const int seed = w->Int();
      if (seed < 0) w->Fail("must be >= 0, got " + std::to_string(seed));
      pl.layout_seed = static_cast<std::uint64_t>(seed);
    }
    if (auto w = po.Optional("wall_color")) pl.wall_color = w->Color();
    if (pl.poster_centre_z + 0.5 * pl.poster_height > pl.height) {
      v->Fail("the posters (centre z + height / 2) must be below the ceiling (" + Num(pl.height) + " m)");
    }
  }
  if (p.generator == "places") {
    if (!o.Has("places")) root.Fail("generator \"places\" needs \"places\"");
    if (!p.support.enabled || p.support.size_x != p.places.length || p.support.size_y != p.places.width) {
      (o.Has("support") ? o.Required("support") : root)
          .Fail("generator \"places\": the support is the corridor floor; it must be enabled and "
                "places.length x places.width (" + Num(p.places.length) + " x " + Num(p.places.width) + " m)");
    }
    if (p.num_objects.max > p.places.cabinets) {
      o.Required("num_objects").Fail("must be <= places.cabinets (" + std::to_string(p.places.cabinets) +
                                     "): objects stand on the cabinets");
    }
    for (const char* key : {"placement", "bin", "physics", "visib_fract", "rig", "frames_per_scene",
                            "distractors", "person", "always_objects", "absent_objects",
                            "duplicates"}) {
      if (o.Has(key)) o.Required(key).Fail("not used by generator \"places\"");
    }
  }
  if (auto v = o.Optional("rig")) {
    p.rig = ParseRig(*v);
    if (p.rig.type != RigPreset::Type::kLookAtRandom && o.Has("frames_per_scene")) {
      o.Required("frames_per_scene").Fail("only with the look_at_random rig (rig \"" + p.rig.name +
                                          "\" decides the views)");
    }
  }
  if (p.person.enabled && p.rig.type != RigPreset::Type::kShopFloor) {
    o.Required("person").Fail("needs the shopfloor rig (its \"frames\" are the person's time steps)");
  }
  return p;
}

ScenePreset LoadPreset(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw SceneError(path.string(), "", "cannot open file: no such file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SceneError(path.string(), "", "cannot open file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParsePreset(ss.str(), path.string());
}

ScenePreset FindPreset(const std::string& name_or_path) {
  std::error_code ec;
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               (name_or_path.size() > 5 &&
                                name_or_path.compare(name_or_path.size() - 5, 5, ".json") == 0) ||
                               std::filesystem::is_regular_file(name_or_path, ec);
  if (looks_like_path) return LoadPreset(name_or_path);
  const std::filesystem::path dir = AssetsDir() / "scenes";
  const std::filesystem::path file = dir / (name_or_path + ".json");
  if (std::filesystem::is_regular_file(file, ec)) return LoadPreset(file);
  std::vector<std::string> names;
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".json") names.push_back(it->path().stem().string());
  }
  std::sort(names.begin(), names.end());
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  throw SceneError(name_or_path, "",
                   "unknown scene preset (looked in " + dir.string() + "; available: " +
                       (list.empty() ? "none" : list) + ")");
}

// ----------------------------------------------------------------------- footprints

Footprint FootprintOf(const ModelInfo& info, const Eigen::Isometry3d& world_from_obj,
                      double grow) {
  const double x0 = info.min.x() - grow, y0 = info.min.y() - grow;
  const double x1 = info.min.x() + info.size.x() + grow;
  const double y1 = info.min.y() + info.size.y() + grow;
  const Eigen::Vector2d local[4] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  const Eigen::Matrix2d R = world_from_obj.linear().topLeftCorner<2, 2>();
  const Eigen::Vector2d t = world_from_obj.translation().head<2>();
  Footprint f;
  for (int i = 0; i < 4; ++i) f.corners[i] = R * local[i] + t;
  return f;
}

bool FootprintsOverlap(const Footprint& a, const Footprint& b) {
  return !Separated(a, b, a) && !Separated(a, b, b);
}

// ---------------------------------------------------------------------------- views

Eigen::Vector3d EyeFromSpherical(const Eigen::Vector3d& target, double distance,
                                 double elevation_deg, double azimuth_deg) {
  const double el = elevation_deg * kDegToRad, az = azimuth_deg * kDegToRad;
  return target + distance * Eigen::Vector3d(std::cos(el) * std::cos(az),
                                             std::cos(el) * std::sin(az), std::sin(el));
}

Eigen::Isometry3d SampleLookAt(RandomStream& rng, const ViewRange& view,
                               const Eigen::Vector3d& target) {
  const double d = view.distance.Sample(rng);
  const double el = view.elevation_deg.Sample(rng);
  const double az = view.azimuth_deg.Sample(rng);
  return LookAt(EyeFromSpherical(target, d, el, az), target);
}

std::vector<Eigen::Isometry3d> SampleViewSphere(int n, double radius,
                                                const Eigen::Vector3d& center,
                                                bool hemisphere) {
  std::vector<Eigen::Isometry3d> poses;
  if (n <= 0) return poses;
  poses.reserve(n);
  const double golden_angle = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double f = (i + 0.5) / n;
    const double z = hemisphere ? 1.0 - f : 1.0 - 2.0 * f;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden_angle * i;
    const Eigen::Vector3d dir(r * std::cos(phi), r * std::sin(phi), z);
    poses.push_back(LookAt(center + radius * dir, center));
  }
  return poses;
}

// -------------------------------------------------------------------------- generator

std::vector<CameraSpec> RigCameras(const CameraPreset& camera, int view_index,
                                   const Eigen::Isometry3d& world_from_rig) {
  std::vector<CameraSpec> cams;
  const std::string view = "view" + std::to_string(view_index);
  if (camera.rig_sensors.empty()) {
    CameraSpec cam;
    cam.name = view;
    cam.sensor = camera.sensor;
    cam.intrinsics = camera.intrinsics;
    cam.min_depth = camera.min_depth;
    cam.max_depth = camera.max_depth;
    cam.world_from_cam = world_from_rig;
    cams.push_back(cam);
    return cams;
  }
  for (const RigSensorPreset& rs : camera.rig_sensors) {
    CameraSpec cam;
    cam.name = view + "_" + rs.name;
    cam.sensor = rs.sensor;
    cam.intrinsics = rs.intrinsics;
    cam.min_depth = rs.min_depth;
    cam.max_depth = rs.max_depth;
    cam.world_from_cam = world_from_rig * rs.cam_from_rig.inverse();
    cams.push_back(cam);
  }
  return cams;
}

Scene GenerateScene(const ScenePreset& preset, const ModelLibrary& library,
                    std::uint64_t scene_seed, std::vector<std::string>* warnings,
                    GenerateTiming* timing) {
  // Every id must exist whatever the seed draws, so errors do not depend on the seed.
  auto check_ids = [&](const std::vector<int>& ids, const char* key) {
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (!library.Contains(ids[i])) {
        throw SceneError(preset.source.empty() ? preset.name : preset.source,
                         std::string("/") + key + "/" + std::to_string(i),
                         "unknown model id " + std::to_string(ids[i]));
      }
    }
  };
  check_ids(preset.objects, "objects");
  check_ids(preset.distractors, "distractors");
  for (int id : PropIds(preset)) {
    if (!library.Contains(id)) {
      throw SceneError(preset.source.empty() ? preset.name : preset.source, "",
                       "the model library lacks prop model " + std::to_string(id) +
                           " of this preset (add them with AddPropModels, scenes/props.h)");
    }
  }
  if (preset.generator == "places") return GeneratePlacesScene(preset, library, scene_seed, warnings);

  // Independent streams so that, e.g., the cameras do not change when a model's size
  // changes the number of placement tries.
  RandomStream layout_rng(HashKey({scene_seed, 1}));
  RandomStream look_rng(HashKey({scene_seed, 2}));
  RandomStream camera_rng(HashKey({scene_seed, 3}));

  Scene s;
  s.name = preset.name + "_" + std::to_string(scene_seed);
  s.support = preset.support;
  for (int i = 0; i < 3; ++i) {
    s.background[i] = static_cast<float>(
        Range{preset.background_min[i], preset.background_max[i]}.Sample(look_rng));
  }
  if (preset.random_lights) {
    s.lights.clear();
    const LightRandomization& r = preset.light_randomization;
    const int count = r.count.Sample(look_rng);
    for (int i = 0; i < count; ++i) {
      Light l;
      l.type = Light::Type::kDirectional;
      const double el = r.elevation_deg.Sample(look_rng);
      const double az = r.azimuth_deg.Sample(look_rng);
      l.direction = -EyeFromSpherical(Eigen::Vector3d::Zero(), 1.0, el, az);
      l.intensity = r.intensity.Sample(look_rng);
      s.lights.push_back(l);
    }
  } else {
    s.lights = preset.lights;
  }
  s.ambient = preset.ambient.Sample(look_rng);
  s.shadows = preset.shadows;
  if (!preset.support_textures.empty()) {
    RandomStream texture_rng(HashKey({scene_seed, 5}));
    s.support.texture = preset.support_textures[texture_rng.UniformInt(
        0, static_cast<int>(preset.support_textures.size()) - 1)];
  }

  // Which objects: targets, then distractors.
  struct Item {
    int id;
    bool is_target;
  };
  std::vector<Item> items;
  const int n_targets = preset.num_objects.Sample(layout_rng);
  if (preset.always_objects.empty() && preset.absent_objects.empty()) {
    for (int id : Choose(preset.objects, n_targets, layout_rng)) items.push_back({id, true});
  } else {
    // The always-present ones, then the rest drawn from the others (never the absent ones).
    for (int id : preset.always_objects) items.push_back({id, true});
    std::vector<int> others;
    for (int id : preset.objects) {
      if (!std::count(preset.always_objects.begin(), preset.always_objects.end(), id) &&
          !std::count(preset.absent_objects.begin(), preset.absent_objects.end(), id)) {
        others.push_back(id);
      }
    }
    const int n_rest = std::max(0, n_targets - static_cast<int>(preset.always_objects.size()));
    for (int id : Choose(others, n_rest, layout_rng)) items.push_back({id, true});
  }
  // Duplicates: copies of chosen targets, from their own stream.
  if (!items.empty() && preset.duplicates.max > 0) {
    RandomStream dup_rng(HashKey({scene_seed, 7}));
    const int chosen = static_cast<int>(items.size());
    const int n_dup = preset.duplicates.Sample(dup_rng);
    for (int k = 0; k < n_dup; ++k) items.push_back({items[dup_rng.UniformInt(0, chosen - 1)].id, true});
  }
  const int n_distractors = preset.num_distractors.Sample(layout_rng);
  for (int id : Choose(preset.distractors, n_distractors, layout_rng)) {
    items.push_back({id, false});
  }

  // Larger footprints first: random sequential placement jams less often that way.
  std::vector<double> area;
  for (const Item& item : items) {
    const ModelInfo& info = library.Get(item.id)->info;
    area.push_back((info.size.x() + preset.min_gap) * (info.size.y() + preset.min_gap));
  }
  std::vector<std::size_t> order(items.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return area[a] > area[b]; });
  std::vector<Item> sorted;
  for (std::size_t i : order) sorted.push_back(items[i]);
  items = std::move(sorted);

  const double half_x = 0.5 * preset.placement_size_x;
  const double half_y = 0.5 * preset.placement_size_y;
  const double grow = 0.5 * preset.min_gap;
  std::vector<Footprint> placed;
  if (preset.drop) {
    // Random xy (bounding circle inside the area), then physics: objects may stack.
    for (const Item& item : items) {
      const ModelInfo& info = library.Get(item.id)->info;
      const double r = 0.5 * info.diameter;
      const double ax = std::max(0.0, half_x - r), ay = std::max(0.0, half_y - r);
      ObjectInstance inst;
      inst.obj_id = item.id;
      inst.is_target = item.is_target;
      const double x = ax > 0 ? layout_rng.Uniform(-ax, ax) : 0.0;
      const double y = ay > 0 ? layout_rng.Uniform(-ay, ay) : 0.0;
      inst.world_from_obj.translation() =
          Eigen::Vector3d(x, y, 0) - (info.min + 0.5 * info.size).cwiseProduct(Eigen::Vector3d(1, 1, 0));
      s.instances.push_back(inst);
    }
    SettleOptions so = preset.physics;
    so.seed = HashKey({scene_seed, 4});
    const auto t0 = std::chrono::steady_clock::now();
    const SettleReport report = SettleScene(s, library, so);
    if (timing) {
      timing->physics_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    if (!report.at_rest && warnings) {
      warnings->push_back(s.name + ": physics did not come to rest in " +
                          std::to_string(report.steps) + " steps (max speed " +
                          Num(report.max_speed) + " m/s)");
    }
  }
  for (const Item& item : preset.drop ? std::vector<Item>{} : items) {
    const ModelInfo& info = library.Get(item.id)->info;
    bool ok = false;
    Eigen::Isometry3d world_from_obj = Eigen::Isometry3d::Identity();
    for (int t = 0; t < preset.max_tries && !ok; ++t) {
      const double x = layout_rng.Uniform(-half_x, half_x);
      const double y = layout_rng.Uniform(-half_y, half_y);
      const double yaw = preset.yaw_deg.Sample(layout_rng) * kDegToRad;
      world_from_obj = Eigen::Isometry3d::Identity();
      world_from_obj.translation() = Eigen::Vector3d(x, y, -info.min.z());
      world_from_obj.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      if (!InsideArea(FootprintOf(info, world_from_obj, 0), half_x, half_y)) continue;
      const Footprint grown = FootprintOf(info, world_from_obj, grow);
      ok = std::none_of(placed.begin(), placed.end(),
                        [&](const Footprint& f) { return FootprintsOverlap(f, grown); });
      if (ok) placed.push_back(grown);
    }
    if (ok) {
      ObjectInstance inst;
      inst.obj_id = item.id;
      inst.world_from_obj = world_from_obj;
      inst.is_target = item.is_target;
      s.instances.push_back(inst);
    } else if (warnings) {
      warnings->push_back(s.name + ": model " + std::to_string(item.id) + " did not fit after " +
                          std::to_string(preset.max_tries) + " tries; left out");
    }
  }

  // Props after the objects (gt_id order: objects, then props).
  if (preset.drop && preset.physics.bin && preset.bin_visible) {
    ObjectInstance bin;
    bin.obj_id = kBinPropId;
    bin.is_target = false;
    s.instances.push_back(bin);
  }
  if (preset.floor.enabled) {
    ObjectInstance floor;
    floor.obj_id = kFloorPropId;
    floor.is_target = false;
    s.instances.push_back(floor);
  }

  std::vector<Eigen::Isometry3d> rig_poses;
  const RigPreset& rig = preset.rig;
  switch (rig.type) {
    case RigPreset::Type::kLookAtRandom:
      break;
    case RigPreset::Type::kQuarterSphere: {
      QuarterSphereOptions q = rig.quarter_sphere;
      q.front_azimuth_deg = rig.front_azimuth_deg.Sample(camera_rng);
      rig_poses = QuarterSphereRig(q);
      break;
    }
    case RigPreset::Type::kViewSphere:
      rig_poses = SampleViewSphere(rig.view_sphere_views, rig.view_sphere_distance,
                                   Eigen::Vector3d::Zero(), rig.view_sphere_hemisphere);
      break;
    case RigPreset::Type::kTurntable: {
      TurntableOptions t = rig.turntable;
      t.start_azimuth_deg = rig.start_azimuth_deg.Sample(camera_rng);
      rig_poses = TurntableRig(t);
      break;
    }
    case RigPreset::Type::kTrajectory:
      rig_poses = SmoothTrajectory(camera_rng, rig.trajectory);
      break;
    case RigPreset::Type::kShopFloor: {
      // Time steps: the fixed cameras again at every step (camera k = step * C + c).
      const std::vector<Eigen::Isometry3d> fixed = ShopFloorRig(rig.shopfloor);
      for (int f = 0; f < rig.shopfloor_frames; ++f) rig_poses.insert(rig_poses.end(), fixed.begin(), fixed.end());
      if (preset.person.enabled) {
        RandomStream person_rng(HashKey({scene_seed, 6}));
        s.instances.push_back(WalkingPerson(preset, rig.shopfloor_frames, person_rng));
      }
      break;
    }
  }
  if (rig.type == RigPreset::Type::kShopFloor) {
    const int per_step = static_cast<int>(rig_poses.size()) / rig.shopfloor_frames;
    for (std::size_t k = 0; k < rig_poses.size(); ++k) {
      for (CameraSpec& cam : RigCameras(preset.camera, static_cast<int>(k), rig_poses[k])) {
        cam.frame = static_cast<int>(k) / per_step;
        s.cameras.push_back(std::move(cam));
      }
    }
    return s;
  }
  if (rig.type != RigPreset::Type::kLookAtRandom) {
    for (std::size_t k = 0; k < rig_poses.size(); ++k) {
      for (CameraSpec& cam : RigCameras(preset.camera, static_cast<int>(k), rig_poses[k])) {
        s.cameras.push_back(std::move(cam));
      }
    }
    return s;
  }
  for (int k = 0; k < preset.frames_per_scene; ++k) {
    const double j = preset.camera.look_at_jitter;
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    if (j > 0) {
      target.x() = camera_rng.Uniform(-j, j);
      target.y() = camera_rng.Uniform(-j, j);
    }
    const Eigen::Isometry3d world_from_rig = SampleLookAt(camera_rng, preset.camera.view, target);
    for (CameraSpec& cam : RigCameras(preset.camera, k, world_from_rig)) {
      s.cameras.push_back(std::move(cam));
    }
  }
  return s;
}

}  // namespace testbed
