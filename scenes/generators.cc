// Scene generation (generator "tabletop"; "places" is in places.cc): the named passes of
// GenerateScene, the footprint test of the upright layout and the view samplers.
#include "scenes/generators.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "scenes/props.h"
#include "scenes/scene_json.h"

namespace testbed {

using scenes_internal::PreciseNumberText;

namespace {

constexpr double kDegToRad = M_PI / 180.0;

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

// ------------------------------------------------------------------ generation passes

// One object to place: a model id and whether it is a detection target.
struct Item {
  int id;
  bool is_target;
};

// Every id must exist whatever the seed draws, so errors do not depend on the seed.
void CheckPresetIds(const ScenePreset& preset, const ModelLibrary& library) {
  const std::string source = preset.source.empty() ? preset.name : preset.source;
  auto check_ids = [&](const std::vector<int>& ids, const char* key) {
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (!library.Contains(ids[i])) {
        throw SceneError(source, std::string("/") + key + "/" + std::to_string(i),
                         "unknown model id " + std::to_string(ids[i]));
      }
    }
  };
  check_ids(preset.objects, "objects");
  check_ids(preset.distractors, "distractors");
  for (int id : PropIds(preset)) {
    if (!library.Contains(id)) {
      throw SceneError(source, "",
                       "the model library lacks prop model " + std::to_string(id) +
                           " of this preset (add them with AddPropModels, scenes/props.h)");
    }
  }
}

// Background, lights, ambient and shadows from `look_rng`; the support texture from its
// own stream.
void DrawLook(const ScenePreset& preset, std::uint64_t scene_seed, RandomStream& look_rng, Scene* s) {
  for (int i = 0; i < 3; ++i) {
    s->background[i] = static_cast<float>(
        Range{preset.background_min[i], preset.background_max[i]}.Sample(look_rng));
  }
  if (preset.random_lights) {
    s->lights.clear();
    const LightRandomization& r = preset.light_randomization;
    const int count = r.count.Sample(look_rng);
    for (int i = 0; i < count; ++i) {
      Light l;
      l.type = Light::Type::kDirectional;
      const double el = r.elevation_deg.Sample(look_rng);
      const double az = r.azimuth_deg.Sample(look_rng);
      l.direction = -EyeFromSpherical(Eigen::Vector3d::Zero(), 1.0, el, az);
      l.intensity = r.intensity.Sample(look_rng);
      s->lights.push_back(l);
    }
  } else {
    s->lights = preset.lights;
  }
  s->ambient = preset.ambient.Sample(look_rng);
  s->shadows = preset.shadows;
  if (!preset.support_textures.empty()) {
    RandomStream texture_rng(HashKey({scene_seed, 5}));
    s->support.texture = preset.support_textures[texture_rng.UniformInt(
        0, static_cast<int>(preset.support_textures.size()) - 1)];
  }
}

// Which objects: targets (the always-present ones first), their duplicates (own
// stream), then distractors.
std::vector<Item> ChooseItems(const ScenePreset& preset, std::uint64_t scene_seed,
                              RandomStream& layout_rng) {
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
  return items;
}

// Larger footprints first (stable): random sequential placement jams less often that way.
std::vector<Item> LargestFootprintFirst(const std::vector<Item>& items, const ModelLibrary& library,
                                        double min_gap) {
  std::vector<double> area;
  for (const Item& item : items) {
    const ModelInfo& info = library.Get(item.id)->info;
    area.push_back((info.size.x() + min_gap) * (info.size.y() + min_gap));
  }
  std::vector<std::size_t> order(items.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return area[a] > area[b]; });
  std::vector<Item> sorted;
  for (std::size_t i : order) sorted.push_back(items[i]);
  return sorted;
}

// "drop": random xy (bounding circle inside the area), then physics: objects may stack.
void DropAndSettle(const ScenePreset& preset, const ModelLibrary& library,
                   const std::vector<Item>& items, std::uint64_t scene_seed,
                   RandomStream& layout_rng, Scene* s, std::vector<std::string>* warnings,
                   GenerateTiming* timing) {
  const double half_x = 0.5 * preset.placement_size_x;
  const double half_y = 0.5 * preset.placement_size_y;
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
    s->instances.push_back(inst);
  }
  SettleOptions so = preset.physics;
  so.seed = HashKey({scene_seed, 4});
  const auto t0 = std::chrono::steady_clock::now();
  const SettleReport report = SettleScene(*s, library, so);
  if (timing) {
    timing->physics_s +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (!report.at_rest && warnings) {
    warnings->push_back(s->name + ": physics did not come to rest in " +
                        std::to_string(report.steps) + " steps (max speed " +
                        PreciseNumberText(report.max_speed) + " m/s)");
  }
}

// The cells (ix, iy) of the grid that the footprint touches (overlaps, cells grown by
// 1 um so that an edge on a cell boundary counts for both cells).
std::vector<Eigen::Vector2i> CellsTouched(const Footprint& f, const GridSeparation& g) {
  Eigen::Vector2d lo = f.corners[0], hi = f.corners[0];
  for (const Eigen::Vector2d& c : f.corners) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
  const auto cell = [&](double v, double o) { return static_cast<int>(std::floor((v - o) / g.cell_m)); };
  std::vector<Eigen::Vector2i> cells;
  constexpr double kEps = 1e-6;
  for (int iy = cell(lo.y() - kEps, g.origin.y()); iy <= cell(hi.y() + kEps, g.origin.y()); ++iy) {
    for (int ix = cell(lo.x() - kEps, g.origin.x()); ix <= cell(hi.x() + kEps, g.origin.x()); ++ix) {
      const double x0 = g.origin.x() + ix * g.cell_m - kEps, y0 = g.origin.y() + iy * g.cell_m - kEps;
      const double x1 = x0 + g.cell_m + 2 * kEps, y1 = y0 + g.cell_m + 2 * kEps;
      const Footprint square{{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}};
      if (FootprintsOverlap(f, square)) cells.emplace_back(ix, iy);
    }
  }
  return cells;
}

// True when no cell of `a` is within `empty_cells` cells (Chebyshev) of a cell of `b`:
// at least that many whole empty cells lie between the two in x or in y.
bool GridSeparated(const std::vector<Eigen::Vector2i>& a, const std::vector<Eigen::Vector2i>& b, int empty_cells) {
  for (const Eigen::Vector2i& p : a)
    for (const Eigen::Vector2i& q : b)
      if ((p - q).cwiseAbs().maxCoeff() <= empty_cells) return false;
  return true;
}

// "upright": each item gets max_tries random poses until its footprint fits inside the
// area without overlapping the ones placed before. Sequential placement can jam (the
// first items take the room a later large one needs, e.g. four of paper 004's items under
// grid_separation), so when an item never fits the whole layout is drawn again, up to
// kUprightLayoutAttempts times from the continuing stream; the first complete layout is
// kept, else the first with the most items, and the items it leaves out are reported.
// A layout that is complete at the first attempt is the same as without the retries.
constexpr int kUprightLayoutAttempts = 20;

void PlaceUpright(const ScenePreset& preset, const ModelLibrary& library,
                  const std::vector<Item>& items, RandomStream& layout_rng, Scene* s,
                  std::vector<std::string>* warnings) {
  const double half_x = 0.5 * preset.placement_size_x;
  const double half_y = 0.5 * preset.placement_size_y;
  const double grow = 0.5 * preset.min_gap;
  const GridSeparation& grid = preset.grid_separation;
  std::vector<ObjectInstance> best;
  std::vector<int> best_missing;
  for (int attempt = 0; attempt < kUprightLayoutAttempts; ++attempt) {
    std::vector<ObjectInstance> layout;
    std::vector<int> missing;
    std::vector<Footprint> placed;
    std::vector<std::vector<Eigen::Vector2i>> placed_cells;  // grid_separation
    for (const Item& item : items) {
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
        std::vector<Eigen::Vector2i> cells;
        if (ok && grid.Enabled()) {
          cells = CellsTouched(FootprintOf(info, world_from_obj, 0), grid);
          ok = std::all_of(placed_cells.begin(), placed_cells.end(), [&](const std::vector<Eigen::Vector2i>& c) {
            return GridSeparated(cells, c, grid.empty_cells);
          });
        }
        if (ok) {
          placed.push_back(grown);
          placed_cells.push_back(std::move(cells));
        }
      }
      if (ok) {
        ObjectInstance inst;
        inst.obj_id = item.id;
        inst.world_from_obj = world_from_obj;
        inst.is_target = item.is_target;
        layout.push_back(inst);
      } else {
        missing.push_back(item.id);
      }
    }
    if (attempt == 0 || layout.size() > best.size()) {
      best = std::move(layout);
      best_missing = std::move(missing);
    }
    if (best_missing.empty()) break;
  }
  s->instances.insert(s->instances.end(), best.begin(), best.end());
  if (warnings)
    for (int id : best_missing)
      warnings->push_back(s->name + ": model " + std::to_string(id) + " did not fit after " +
                          std::to_string(preset.max_tries) + " tries in each of " +
                          std::to_string(kUprightLayoutAttempts) + " layouts; left out");
}

// Props after the objects (gt_id order: objects, then props): bin walls, floor.
void AddStaticProps(const ScenePreset& preset, Scene* s) {
  if (preset.drop && preset.physics.bin && preset.bin_visible) {
    ObjectInstance bin;
    bin.obj_id = kBinPropId;
    bin.is_target = false;
    s->instances.push_back(bin);
  }
  if (preset.floor.enabled) {
    ObjectInstance floor;
    floor.obj_id = kFloorPropId;
    floor.is_target = false;
    s->instances.push_back(floor);
  }
}

// The view poses of a rig other than look_at_random (per-scene draws from camera_rng).
// The shop floor repeats its fixed cameras at every time step and adds the walking
// person (own stream) to the scene.
std::vector<Eigen::Isometry3d> RigPoses(const ScenePreset& preset, std::uint64_t scene_seed,
                                        RandomStream& camera_rng, Scene* s) {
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
        s->instances.push_back(WalkingPerson(preset, rig.shopfloor_frames, person_rng));
      }
      break;
    }
  }
  return rig_poses;
}

// The cameras: one per rig pose (the shop floor's carry their time step), or for the
// look_at_random rig frames_per_scene SampleLookAt draws around a jittered target.
void AddCameras(const ScenePreset& preset, const std::vector<Eigen::Isometry3d>& rig_poses,
                RandomStream& camera_rng, Scene* s) {
  const RigPreset& rig = preset.rig;
  if (rig.type == RigPreset::Type::kShopFloor) {
    const int per_step = static_cast<int>(rig_poses.size()) / rig.shopfloor_frames;
    for (std::size_t k = 0; k < rig_poses.size(); ++k) {
      for (CameraSpec& cam : RigCameras(preset.camera, static_cast<int>(k), rig_poses[k])) {
        cam.frame = static_cast<int>(k) / per_step;
        s->cameras.push_back(std::move(cam));
      }
    }
    return;
  }
  if (rig.type != RigPreset::Type::kLookAtRandom) {
    for (std::size_t k = 0; k < rig_poses.size(); ++k) {
      for (CameraSpec& cam : RigCameras(preset.camera, static_cast<int>(k), rig_poses[k])) {
        s->cameras.push_back(std::move(cam));
      }
    }
    return;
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
      s->cameras.push_back(std::move(cam));
    }
  }
}

}  // namespace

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
    cam.min_depth_m = camera.min_depth_m;
    cam.max_depth_m = camera.max_depth_m;
    cam.world_from_cam = world_from_rig;
    cams.push_back(cam);
    return cams;
  }
  for (const RigSensorPreset& rs : camera.rig_sensors) {
    CameraSpec cam;
    cam.name = view + "_" + rs.name;
    cam.sensor = rs.sensor;
    cam.intrinsics = rs.intrinsics;
    cam.min_depth_m = rs.min_depth_m;
    cam.max_depth_m = rs.max_depth_m;
    cam.world_from_cam = world_from_rig * rs.cam_from_rig.inverse();
    cams.push_back(cam);
  }
  return cams;
}

Scene GenerateScene(const ScenePreset& preset, const ModelLibrary& library,
                    std::uint64_t scene_seed, std::vector<std::string>* warnings,
                    GenerateTiming* timing) {
  CheckPresetIds(preset, library);
  if (preset.generator == "places") return GeneratePlacesScene(preset, library, scene_seed, warnings);

  // Independent streams so that, e.g., the cameras do not change when a model's size
  // changes the number of placement tries.
  RandomStream layout_rng(HashKey({scene_seed, 1}));
  RandomStream look_rng(HashKey({scene_seed, 2}));
  RandomStream camera_rng(HashKey({scene_seed, 3}));

  Scene s;
  s.name = preset.name + "_" + std::to_string(scene_seed);
  s.support = preset.support;
  DrawLook(preset, scene_seed, look_rng, &s);
  const std::vector<Item> items =
      LargestFootprintFirst(ChooseItems(preset, scene_seed, layout_rng), library, preset.min_gap);
  if (preset.drop) {
    DropAndSettle(preset, library, items, scene_seed, layout_rng, &s, warnings, timing);
  } else {
    PlaceUpright(preset, library, items, layout_rng, &s, warnings);
  }
  AddStaticProps(preset, &s);
  const std::vector<Eigen::Isometry3d> rig_poses = RigPoses(preset, scene_seed, camera_rng, &s);
  AddCameras(preset, rig_poses, camera_rng, &s);
  return s;
}

}  // namespace testbed
