// Strict reading of scene presets (schema: assets/scenes/README.md). ParsePreset reads
// the document in named passes, one per group of keys, in a fixed order (so that of two
// errors in one file the same one is always reported).
#include "scenes/preset.h"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "core/asset_paths.h"
#include "core/limits.h"
#include "models/textures.h"
#include "scenes/props.h"
#include "scenes/scene_json.h"

namespace testbed {

using scenes_internal::Json;
using scenes_internal::JsonCursor;
using scenes_internal::JsonObject;
using scenes_internal::PreciseNumberText;

namespace {

std::string Num(double v) { return PreciseNumberText(v); }

// ------------------------------------------------------------------------ value forms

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

// ParseRange then CheckRange.
Range ParseCheckedRange(const JsonCursor& c, double lo, double hi, bool lo_open,
                        const std::string& what) {
  const Range r = ParseRange(c);
  CheckRange(c, r, lo, hi, lo_open, what);
  return r;
}

// An integer >= lo ("must be >= LO, got V").
int IntAtLeast(const JsonCursor& c, int lo) {
  const int v = c.Int();
  if (v < lo) c.Fail("must be >= " + std::to_string(lo) + ", got " + std::to_string(v));
  return v;
}

// A non-empty string ("must not be empty").
std::string NonEmptyString(const JsonCursor& c) {
  std::string s = c.String();
  if (s.empty()) c.Fail("must not be empty");
  return s;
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

// ----------------------------------------------------------------------------- camera

RigSensorPreset ParseRigSensor(const JsonCursor& e, const CameraPreset& cam,
                               std::set<std::string>* names) {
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
  if (!names->insert(rs.name).second) nm.Fail("duplicate rig sensor name \"" + rs.name + "\"");
  if (auto w = so.Optional("sensor")) rs.sensor = NonEmptyString(*w);
  rs.intrinsics = cam.intrinsics;
  if (auto w = so.Optional("intrinsics")) rs.intrinsics = scenes_internal::ParseIntrinsics(*w);
  if (auto w = so.Optional("cam_from_rig")) rs.cam_from_rig = scenes_internal::ParsePose(*w, false);
  rs.min_depth_m = cam.min_depth_m;
  rs.max_depth_m = cam.max_depth_m;
  if (auto w = so.Optional("min_depth")) rs.min_depth_m = w->NonNegativeDouble();
  if (auto w = so.Optional("max_depth")) rs.max_depth_m = w->PositiveDouble();
  if (rs.max_depth_m <= rs.min_depth_m) {
    (so.Has("max_depth") ? so.Required("max_depth") : e)
        .Fail("max_depth (" + Num(rs.max_depth_m) + ") must be > min_depth (" +
              Num(rs.min_depth_m) + ")");
  }
  return rs;
}

CameraPreset ParseCameraPreset(const JsonCursor& c) {
  CameraPreset cam;
  JsonObject o(c, {"sensor", "intrinsics", "distance", "elevation_deg", "azimuth_deg",
                   "look_at_jitter", "min_depth", "max_depth", "rig_sensors"});
  if (auto v = o.Optional("sensor")) cam.sensor = NonEmptyString(*v);
  cam.intrinsics = scenes_internal::ParseIntrinsics(o.Required("intrinsics"));
  cam.view.distance = ParseCheckedRange(o.Required("distance"), 0.0, 1e6, true, " metres");
  cam.view.elevation_deg = ParseCheckedRange(o.Required("elevation_deg"), 0.0, 90.0, true, " degrees");
  if (auto v = o.Optional("azimuth_deg")) cam.view.azimuth_deg = ParseRange(*v);
  if (auto v = o.Optional("look_at_jitter")) cam.look_at_jitter = v->NonNegativeDouble();
  if (auto v = o.Optional("min_depth")) cam.min_depth_m = v->NonNegativeDouble();
  if (auto v = o.Optional("max_depth")) {
    cam.max_depth_m = v->PositiveDouble();
    if (cam.max_depth_m <= cam.min_depth_m) {
      v->Fail("must be > min_depth (" + Num(cam.min_depth_m) + "), got " + Num(cam.max_depth_m));
    }
  } else if (cam.max_depth_m <= cam.min_depth_m) {
    o.Required("min_depth").Fail("must be < max_depth (10 by default)");
  }
  if (auto v = o.Optional("rig_sensors")) {
    if (o.Has("sensor")) {
      o.Required("sensor").Fail("not allowed with \"rig_sensors\" (each rig sensor names its own)");
    }
    std::set<std::string> names;
    for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
      cam.rig_sensors.push_back(ParseRigSensor(v->At(i), cam, &names));
    }
    if (cam.rig_sensors.empty()) v->Fail("must list at least one sensor");
  }
  return cam;
}

// ------------------------------------------------------------------------------- rigs

void ParseQuarterSphereRig(const JsonCursor& c, RigPreset* r) {
  JsonObject o(c, {"type", "distance", "views_per_row", "azimuth_deg", "elevation_deg",
                   "front_azimuth_deg"});
  QuarterSphereOptions& q = r->quarter_sphere;
  if (auto v = o.Optional("distance")) q.distance_m = v->PositiveDouble();
  if (auto v = o.Optional("views_per_row")) {
    q.views_per_row.clear();
    for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) q.views_per_row.push_back(v->At(i).IntIn(1, limits::kMaxViews));
    if (q.views_per_row.empty()) v->Fail("must list at least one row");
  }
  if (auto v = o.Optional("azimuth_deg")) {
    const Range a = ParseCheckedRange(*v, -360.0, 360.0, false, " degrees");
    q.azimuth_min_deg = a.min;
    q.azimuth_max_deg = a.max;
  }
  if (auto v = o.Optional("elevation_deg")) {
    const Range e = ParseCheckedRange(*v, -89.0, 89.0, false, " degrees");
    q.elevation_min_deg = e.min;
    q.elevation_max_deg = e.max;
  }
  if (auto v = o.Optional("front_azimuth_deg")) r->front_azimuth_deg = ParseRange(*v);
}

void ParseViewSphereRig(const JsonCursor& c, RigPreset* r) {
  JsonObject o(c, {"type", "views", "distance", "hemisphere"});
  if (auto v = o.Optional("views")) r->view_sphere_views = v->IntIn(1, limits::kMaxViews);
  if (auto v = o.Optional("distance")) r->view_sphere_distance = v->PositiveDouble();
  if (auto v = o.Optional("hemisphere")) r->view_sphere_hemisphere = v->Bool();
}

void ParseTurntableRig(const JsonCursor& c, RigPreset* r) {
  JsonObject o(c, {"type", "views", "distance", "elevation_deg", "start_azimuth_deg"});
  TurntableOptions& tt = r->turntable;
  if (auto v = o.Optional("views")) tt.views = v->IntIn(1, limits::kMaxViews);
  if (auto v = o.Optional("distance")) tt.distance_m = v->PositiveDouble();
  if (auto v = o.Optional("elevation_deg")) {
    tt.elevation_deg = v->Double();
    if (!(tt.elevation_deg > -90 && tt.elevation_deg < 90)) v->Fail("must be in (-90, 90) degrees");
  }
  if (auto v = o.Optional("start_azimuth_deg")) r->start_azimuth_deg = ParseRange(*v);
}

void ParseTrajectoryRig(const JsonCursor& c, RigPreset* r) {
  JsonObject o(c, {"type", "frames", "keyframes", "distance", "elevation_deg",
                   "azimuth_sweep_deg", "target_jitter"});
  TrajectoryOptions& tr = r->trajectory;
  if (auto v = o.Optional("frames")) tr.frames = v->IntIn(2, limits::kMaxFramesPerScene);
  if (auto v = o.Optional("keyframes")) tr.keyframes = v->IntIn(2, limits::kMaxFramesPerScene);
  if (auto v = o.Optional("distance")) {
    const Range d = ParseCheckedRange(*v, 0.0, 1e6, true, " metres");
    tr.distance_min = d.min;
    tr.distance_max = d.max;
  }
  if (auto v = o.Optional("elevation_deg")) {
    const Range e = ParseCheckedRange(*v, 0.0, 89.999, true, " degrees");
    tr.elevation_min_deg = e.min;
    tr.elevation_max_deg = e.max;
  }
  if (auto v = o.Optional("azimuth_sweep_deg")) tr.azimuth_sweep_deg = v->Double();
  if (auto v = o.Optional("target_jitter")) tr.target_jitter = v->NonNegativeDouble();
}

void ParseShopFloorRig(const JsonCursor& c, RigPreset* r) {
  JsonObject o(c, {"type", "cameras", "size_x", "size_y", "mount_height", "table_height", "frames"});
  ShopFloorOptions& sf = r->shopfloor;
  if (auto v = o.Optional("frames")) r->shopfloor_frames = v->IntIn(1, limits::kMaxFramesPerScene);
  if (auto v = o.Optional("cameras")) sf.cameras = v->IntIn(1, limits::kMaxCameras);
  if (auto v = o.Optional("size_x")) sf.size_x = v->PositiveDouble();
  if (auto v = o.Optional("size_y")) sf.size_y = v->PositiveDouble();
  if (auto v = o.Optional("mount_height")) sf.mount_height = v->PositiveDouble();
  if (auto v = o.Optional("table_height")) sf.table_height = v->NonNegativeDouble();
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
    ParseQuarterSphereRig(c, &r);
  } else if (r.name == "view_sphere") {
    r.type = RigPreset::Type::kViewSphere;
    ParseViewSphereRig(c, &r);
  } else if (r.name == "turntable") {
    r.type = RigPreset::Type::kTurntable;
    ParseTurntableRig(c, &r);
  } else if (r.name == "trajectory") {
    r.type = RigPreset::Type::kTrajectory;
    ParseTrajectoryRig(c, &r);
  } else if (r.name == "shopfloor") {
    r.type = RigPreset::Type::kShopFloor;
    ParseShopFloorRig(c, &r);
  } else {
    t.Fail("unknown rig \"" + r.name +
           "\" (known: look_at_random, quarter_sphere, view_sphere, turntable, trajectory, shopfloor)");
  }
  return r;
}

// ----------------------------------------------------------------------- preset passes

// "name", "description", "generator".
void ParseIdentity(const JsonObject& o, ScenePreset* p) {
  p->name = NonEmptyString(o.Required("name"));
  if (auto v = o.Optional("description")) p->description = v->String();
  const JsonCursor g = o.Required("generator");
  p->generator = g.String();
  if (p->generator != "tabletop" && p->generator != "places") {
    g.Fail("unknown generator \"" + p->generator + "\" (known: tabletop, places)");
  }
}

// A subset of "objects" under `key`: each id listed there, none also in `other`.
std::vector<int> ParseObjectSubset(const JsonObject& o, const std::vector<int>& objects,
                                   const char* key, const std::vector<int>& other,
                                   const char* other_key) {
  std::vector<int> ids;
  if (auto v = o.Optional(key)) {
    ids = ParseIds(*v);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (!std::count(objects.begin(), objects.end(), ids[i])) {
        v->At(i).Fail("model id " + std::to_string(ids[i]) + " is not listed in /objects");
      }
      if (std::count(other.begin(), other.end(), ids[i])) {
        v->At(i).Fail("model id " + std::to_string(ids[i]) + " is also listed in /" + other_key);
      }
    }
  }
  return ids;
}

// "objects", "always_objects", "absent_objects", "num_objects", "duplicates".
void ParseTargets(const JsonObject& o, ScenePreset* p) {
  const JsonCursor objects = o.Required("objects");
  p->objects = ParseIds(objects);
  if (p->objects.empty()) objects.Fail("must list at least one model id");
  p->always_objects = ParseObjectSubset(o, p->objects, "always_objects", {}, "");
  p->absent_objects =
      ParseObjectSubset(o, p->objects, "absent_objects", p->always_objects, "always_objects");
  const JsonCursor n = o.Required("num_objects");
  p->num_objects = ParseIntRange(n);
  const int placeable = static_cast<int>(p->objects.size() - p->absent_objects.size());
  CheckRange(n, p->num_objects, 0, placeable, false,
             p->absent_objects.empty() ? " (the number of listed objects)"
                                       : " (the number of listed objects not in /absent_objects)");
  const int always = static_cast<int>(p->always_objects.size());
  if (p->num_objects.min < always) {
    (n.IsObject() ? n.Key("min") : n)
        .Fail("must be >= " + std::to_string(always) + " (the number of /always_objects), got " +
              std::to_string(p->num_objects.min));
  }
  if (auto v = o.Optional("duplicates")) {
    p->duplicates = ParseIntRange(*v);
    CheckRange(*v, p->duplicates, 0, 64, false, "");
  }
}

// "distractors", "num_distractors".
void ParseDistractors(const JsonObject& o, ScenePreset* p) {
  if (auto v = o.Optional("distractors")) {
    p->distractors = ParseIds(*v);
    for (std::size_t i = 0; i < p->distractors.size(); ++i) {
      if (std::count(p->objects.begin(), p->objects.end(), p->distractors[i])) {
        v->At(i).Fail("model id " + std::to_string(p->distractors[i]) +
                      " is also listed in /objects");
      }
    }
  }
  if (auto v = o.Optional("num_distractors")) {
    p->num_distractors = ParseIntRange(*v);
    CheckRange(*v, p->num_distractors, 0, static_cast<int>(p->distractors.size()), false,
               " (the number of listed distractors)");
  }
}

// "support", "placement_area", "min_gap", "yaw_deg", "max_tries".
void ParseSupportAndArea(const JsonObject& o, ScenePreset* p) {
  if (auto v = o.Optional("support")) p->support = scenes_internal::ParseSupport(*v);
  p->placement_size_x = p->support.size_x;
  p->placement_size_y = p->support.size_y;
  if (auto v = o.Optional("placement_area")) {
    JsonObject a(*v, {"size_x", "size_y"});
    const JsonCursor sx = a.Required("size_x"), sy = a.Required("size_y");
    p->placement_size_x = sx.PositiveDouble();
    p->placement_size_y = sy.PositiveDouble();
    if (p->support.enabled && p->placement_size_x > p->support.size_x) {
      sx.Fail("must be <= support size_x (" + Num(p->support.size_x) + "), got " +
              Num(p->placement_size_x));
    }
    if (p->support.enabled && p->placement_size_y > p->support.size_y) {
      sy.Fail("must be <= support size_y (" + Num(p->support.size_y) + "), got " +
              Num(p->placement_size_y));
    }
  }
  if (auto v = o.Optional("min_gap")) p->min_gap = v->NonNegativeDouble();
  if (auto v = o.Optional("yaw_deg")) p->yaw_deg = ParseRange(*v);
  if (auto v = o.Optional("max_tries")) {
    p->max_tries = v->Int();
    if (p->max_tries <= 0) v->Fail("must be > 0, got " + std::to_string(p->max_tries));
  }
}

// "lights": a fixed list of scene-file lights, or the randomisation object.
void ParseLights(const JsonCursor& v, ScenePreset* p) {
  if (v.IsArray()) {
    p->random_lights = false;
    p->lights.clear();
    for (std::size_t i = 0, n = v.ArraySize(); i < n; ++i) {
      p->lights.push_back(scenes_internal::ParseLight(v.At(i)));
    }
    return;
  }
  p->random_lights = true;
  JsonObject l(v, {"count", "elevation_deg", "azimuth_deg", "intensity"});
  LightRandomization& r = p->light_randomization;
  if (auto c = l.Optional("count")) {
    r.count = ParseIntRange(*c);
    CheckRange(*c, r.count, 0, 16, false, "");
  }
  if (auto c = l.Optional("elevation_deg")) r.elevation_deg = ParseCheckedRange(*c, 0.0, 90.0, true, " degrees");
  if (auto c = l.Optional("azimuth_deg")) r.azimuth_deg = ParseRange(*c);
  if (auto c = l.Optional("intensity")) r.intensity = ParseCheckedRange(*c, 0.0, 1e6, false, "");
}

// "background", "lights", "ambient", "shadows".
void ParseLook(const JsonObject& o, ScenePreset* p) {
  if (auto v = o.Optional("background")) {
    if (v->IsArray()) {
      p->background_min = p->background_max = v->Color();
    } else {
      JsonObject b(*v, {"min", "max"});
      p->background_min = b.Required("min").Color();
      p->background_max = b.Required("max").Color();
      for (int i = 0; i < 3; ++i) {
        if (p->background_min[i] > p->background_max[i]) b.Required("max").At(i).Fail("must be >= min");
      }
    }
  }
  if (auto v = o.Optional("lights")) ParseLights(*v, p);
  if (auto v = o.Optional("ambient")) p->ambient = ParseCheckedRange(*v, 0.0, 1e6, false, "");
  if (auto v = o.Optional("shadows")) p->shadows = v->Bool();
}

// "bin": static walls for the drop placement.
void ParseBin(const JsonCursor& v, ScenePreset* p) {
  if (!p->drop) v.Fail("needs \"placement\": \"drop\"");
  JsonObject b(v, {"size_x", "size_y", "height", "wall_thickness", "visible", "color"});
  p->physics.bin = true;
  if (auto w = b.Optional("visible")) p->bin_visible = w->Bool();
  if (auto w = b.Optional("color")) p->bin_color = w->Color();
  p->physics.bin_size_x = b.Required("size_x").PositiveDouble();
  p->physics.bin_size_y = b.Required("size_y").PositiveDouble();
  p->physics.bin_height = b.Required("height").PositiveDouble();
  if (auto w = b.Optional("wall_thickness")) p->physics.bin_wall_thickness = w->PositiveDouble();
  if (p->support.enabled && (p->physics.bin_size_x > p->support.size_x ||
                             p->physics.bin_size_y > p->support.size_y)) {
    v.Fail("bin must fit on the support (" + Num(p->support.size_x) + " x " +
           Num(p->support.size_y) + " m)");
  }
  p->placement_size_x = p->physics.bin_size_x;
  p->placement_size_y = p->physics.bin_size_y;
}

// "physics": the settling options of the drop placement.
void ParsePhysics(const JsonCursor& v, ScenePreset* p) {
  if (!p->drop) v.Fail("needs \"placement\": \"drop\"");
  JsonObject ph(v, {"steps", "time_step", "max_time_s", "friction", "restitution", "drop_gap"});
  SettleOptions& so = p->physics;
  if (auto w = ph.Optional("steps")) so.steps = w->IntIn(1, limits::kMaxPhysicsSteps);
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

// "placement", "bin", "physics", "grid_separation".
void ParsePlacement(const JsonObject& o, ScenePreset* p) {
  if (auto v = o.Optional("placement")) {
    const std::string m = v->String();
    if (m == "drop") p->drop = true;
    else if (m != "upright") v->Fail("must be \"upright\" or \"drop\", got \"" + m + "\"");
  }
  if (auto v = o.Optional("bin")) ParseBin(*v, p);
  if (auto v = o.Optional("physics")) ParsePhysics(*v, p);
  // "grid_separation": {"cell": m, "origin": [x, y], "empty_cells": n} (upright only).
  if (auto v = o.Optional("grid_separation")) {
    if (p->drop) v->Fail("needs \"placement\": \"upright\" (dropped objects move after placement)");
    JsonObject g(*v, {"cell", "origin", "empty_cells"});
    GridSeparation& gs = p->grid_separation;
    gs.cell_m = g.Required("cell").PositiveDouble();
    if (auto c = g.Optional("origin")) {
      const std::vector<double> xy = c->Doubles(2);
      gs.origin = Eigen::Vector2d(xy[0], xy[1]);
    }
    if (auto e = g.Optional("empty_cells")) gs.empty_cells = e->IntIn(1, 100);
  }
}

// "support_textures", "visib_fract", "visib_attempts".
void ParseStressKnobs(const JsonObject& o, ScenePreset* p) {
  if (auto v = o.Optional("support_textures")) {
    for (std::size_t i = 0, n = v->ArraySize(); i < n; ++i) {
      p->support_textures.push_back(NonEmptyString(v->At(i)));
      const std::string bad = TextureNameError(p->support_textures.back());
      if (!bad.empty()) v->At(i).Fail(bad);
    }
    if (p->support_textures.empty()) v->Fail("must list at least one texture");
  }
  if (auto v = o.Optional("visib_fract")) {
    p->target_visib = true;
    p->visib_fract = ParseCheckedRange(*v, 0.0, 1.0, false, "");
  }
  if (auto v = o.Optional("visib_attempts")) p->visib_attempts = v->IntIn(1, limits::kMaxLayoutAttempts);
}

PersonOptions ParsePerson(const JsonCursor& v) {
  JsonObject po(v, {"height", "speed", "frame_interval_s", "stride", "clearance"});
  PersonOptions pe;
  pe.enabled = true;
  if (auto w = po.Optional("height")) {
    pe.height = w->PositiveDouble();
    if (pe.height > 2.5) w->Fail("must be <= 2.5 m, got " + Num(pe.height));
  }
  if (auto w = po.Optional("speed")) pe.speed = w->NonNegativeDouble();
  if (auto w = po.Optional("frame_interval_s")) pe.frame_interval_s = w->PositiveDouble();
  if (auto w = po.Optional("stride")) pe.stride = w->PositiveDouble();
  if (auto w = po.Optional("clearance")) pe.clearance = w->NonNegativeDouble();
  return pe;
}

FloorOptions ParseFloor(const JsonCursor& v) {
  JsonObject fo(v, {"z", "size_x", "size_y", "color"});
  FloorOptions f;
  f.enabled = true;
  if (auto w = fo.Optional("z")) {
    f.z = w->Double();
    if (!(f.z < 0)) w->Fail("must be < 0 (below the table top), got " + Num(f.z));
  }
  if (auto w = fo.Optional("size_x")) f.size_x = w->PositiveDouble();
  if (auto w = fo.Optional("size_y")) f.size_y = w->PositiveDouble();
  if (auto w = fo.Optional("color")) f.color = w->Color();
  return f;
}

PlacesOptions ParsePlaces(const JsonCursor& v) {
  JsonObject po(v, {"length", "width", "height", "places", "views_per_place", "distance",
                    "angle_deg", "offset", "offset_along", "offset_height", "poster_width", "poster_height", "poster_centre_z",
                    "doors", "cabinets", "layout_seed", "wall_color", "poster_texture", "poster_texture_px"});
  PlacesOptions pl;
  if (auto w = po.Optional("length")) pl.length = w->PositiveDouble();
  if (auto w = po.Optional("width")) {
    pl.width = w->PositiveDouble();
    if (pl.width < 1.0) w->Fail("must be >= 1 m (room for the camera), got " + Num(pl.width));
  }
  if (auto w = po.Optional("height")) {
    pl.height = w->PositiveDouble();
    if (pl.height < 2.2) w->Fail("must be >= 2.2 m (doors are 2.15 m), got " + Num(pl.height));
  }
  if (auto w = po.Optional("places")) pl.places = w->IntIn(1, kMaxPlaces);
  if (auto w = po.Optional("views_per_place")) pl.views_per_place = w->IntIn(1, limits::kMaxViews);
  if (auto w = po.Optional("distance")) pl.distance = ParseCheckedRange(*w, 0.0, 10.0, true, " metres");
  if (auto w = po.Optional("angle_deg")) pl.angle_deg = ParseCheckedRange(*w, -80.0, 80.0, false, " degrees");
  if (auto w = po.Optional("offset")) pl.offset = w->NonNegativeDouble();
  if (auto w = po.Optional("offset_along")) pl.offset_along = ParseCheckedRange(*w, -5.0, 5.0, false, " metres");
  if (auto w = po.Optional("offset_height")) pl.offset_height = ParseCheckedRange(*w, -1.0, 1.0, false, " metres");
  if (auto w = po.Optional("poster_width")) pl.poster_width = w->PositiveDouble();
  if (auto w = po.Optional("poster_height")) pl.poster_height = w->PositiveDouble();
  if (auto w = po.Optional("poster_centre_z")) pl.poster_centre_z = w->PositiveDouble();
  if (auto w = po.Optional("doors")) pl.doors = w->IntIn(0, 20);
  if (auto w = po.Optional("cabinets")) pl.cabinets = w->IntIn(0, 20);
  if (auto w = po.Optional("layout_seed")) pl.layout_seed = static_cast<std::uint64_t>(IntAtLeast(*w, 0));
  if (auto w = po.Optional("wall_color")) pl.wall_color = w->Color();
  if (auto w = po.Optional("poster_texture")) {
    pl.poster_texture = NonEmptyString(*w);
    if (pl.poster_texture != "shapes" && pl.poster_texture != "dead_leaves")
      w->Fail("must be \"shapes\" or \"dead_leaves\", got \"" + pl.poster_texture + "\"");
  }
  if (auto w = po.Optional("poster_texture_px")) pl.poster_texture_px = w->IntIn(64, 4096);
  if (pl.poster_centre_z + 0.5 * pl.poster_height > pl.height) {
    v.Fail("the posters (centre z + height / 2) must be below the ceiling (" + Num(pl.height) + " m)");
  }
  return pl;
}

// Generator "places": its own keys present, the tabletop-only keys absent.
void CheckPlacesGenerator(const JsonObject& o, const ScenePreset& p) {
  const JsonCursor& root = o.cursor();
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
                          "duplicates", "grid_separation"}) {
    if (o.Has(key)) o.Required(key).Fail("not used by generator \"places\"");
  }
}

// "person", "floor", "places" (and the generator's checks), "rig".
void ParsePropsPlacesAndRig(const JsonObject& o, ScenePreset* p) {
  if (auto v = o.Optional("person")) p->person = ParsePerson(*v);
  if (auto v = o.Optional("floor")) p->floor = ParseFloor(*v);
  if (auto v = o.Optional("places")) {
    if (p->generator != "places") v->Fail("only with \"generator\": \"places\"");
    p->places = ParsePlaces(*v);
  }
  if (p->generator == "places") CheckPlacesGenerator(o, *p);
  if (auto v = o.Optional("rig")) {
    p->rig = ParseRig(*v);
    if (p->rig.type != RigPreset::Type::kLookAtRandom && o.Has("frames_per_scene")) {
      o.Required("frames_per_scene").Fail("only with the look_at_random rig (rig \"" + p->rig.name +
                                          "\" decides the views)");
    }
  }
  if (p->person.enabled && p->rig.type != RigPreset::Type::kShopFloor) {
    o.Required("person").Fail("needs the shopfloor rig (its \"frames\" are the person's time steps)");
  }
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
                      "duplicates", "grid_separation"});
  ScenePreset p;
  p.source = source_name;
  ParseIdentity(o, &p);
  ParseTargets(o, &p);
  ParseDistractors(o, &p);
  ParseSupportAndArea(o, &p);
  ParseLook(o, &p);
  p.camera = ParseCameraPreset(o.Required("camera"));
  if (auto v = o.Optional("frames_per_scene")) p.frames_per_scene = v->IntIn(1, limits::kMaxFramesPerScene);
  ParsePlacement(o, &p);
  ParseStressKnobs(o, &p);
  ParsePropsPlacesAndRig(o, &p);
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

}  // namespace testbed
