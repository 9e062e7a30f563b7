// Generator "places" (paper 001's place localisation): a corridor (props.h) whose posters
// are the places; every scene is one session visiting every place views_per_place times.
#include <algorithm>
#include <cmath>

#include "scenes/props.h"

namespace testbed {

namespace {

// Background, lights (a ceiling light: directional from above with a random tilt and
// strength), ambient; no shadows (the ceiling would shadow everything from a
// directional light); the floor texture from its own stream.
void DrawPlacesLook(const ScenePreset& preset, std::uint64_t scene_seed, RandomStream& look_rng,
                    Scene* s) {
  for (int i = 0; i < 3; ++i) {
    s->background[i] = static_cast<float>(
        Range{preset.background_min[i], preset.background_max[i]}.Sample(look_rng));
  }
  s->lights = preset.lights;
  if (preset.random_lights) {
    s->lights.clear();
    const LightRandomization& r = preset.light_randomization;
    const int count = r.count.Sample(look_rng);
    for (int i = 0; i < count; ++i) {
      Light l;
      l.direction = -EyeFromSpherical(Eigen::Vector3d::Zero(), 1.0, r.elevation_deg.Sample(look_rng),
                                      r.azimuth_deg.Sample(look_rng));
      l.intensity = r.intensity.Sample(look_rng);
      s->lights.push_back(l);
    }
  }
  s->ambient = preset.ambient.Sample(look_rng);
  s->shadows = false;
  if (!preset.support_textures.empty()) {
    RandomStream texture_rng(HashKey({scene_seed, 5}));
    s->support.texture = preset.support_textures[texture_rng.UniformInt(
        0, static_cast<int>(preset.support_textures.size()) - 1)];
  }
}

// Targets: objects standing on cabinet tops (at most one per cabinet, random yaw).
void PlaceOnCabinets(const ScenePreset& preset, const ModelLibrary& library,
                     const CorridorGeometry& g, RandomStream& layout_rng, Scene* s,
                     std::vector<std::string>* warnings) {
  std::vector<int> ids = preset.objects;
  const int n = std::min<int>(preset.num_objects.Sample(layout_rng),
                              static_cast<int>(g.cabinet_tops.size()));
  for (int i = 0; i < n; ++i) {
    const int j = layout_rng.UniformInt(i, static_cast<int>(ids.size()) - 1);
    std::swap(ids[i], ids[j]);
  }
  std::vector<int> cabinets(g.cabinet_tops.size());
  for (std::size_t c = 0; c < cabinets.size(); ++c) cabinets[c] = static_cast<int>(c);
  for (int i = 0; i < n; ++i) {
    const int j = layout_rng.UniformInt(i, static_cast<int>(cabinets.size()) - 1);
    std::swap(cabinets[i], cabinets[j]);
    const ModelInfo& info = library.Get(ids[i])->info;
    const Eigen::Vector3d top = g.cabinet_tops[cabinets[i]];
    const Eigen::Vector2d half = g.cabinet_half_sizes[cabinets[i]];
    const double yaw = preset.yaw_deg.Sample(layout_rng) * M_PI / 180;
    ObjectInstance inst;
    inst.obj_id = ids[i];
    inst.world_from_obj.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    // Centre of the model's footprint on a random point of the top, kept inside it.
    const Eigen::Vector2d c_obj = (info.min + 0.5 * info.size).head<2>();
    const double r = 0.5 * std::hypot(info.size.x(), info.size.y());
    const double ax = std::max(0.0, half.x() - r), ay = std::max(0.0, half.y() - r);
    const Eigen::Vector2d at(top.x() + (ax > 0 ? layout_rng.Uniform(-ax, ax) : 0.0),
                             top.y() + (ay > 0 ? layout_rng.Uniform(-ay, ay) : 0.0));
    const Eigen::Vector2d t = at - inst.world_from_obj.linear().topLeftCorner<2, 2>() * c_obj;
    inst.world_from_obj.translation() = Eigen::Vector3d(t.x(), t.y(), top.z() - info.min.z());
    if (r > std::min(half.x(), half.y()) * 1.5 && warnings) {
      warnings->push_back(s->name + ": model " + std::to_string(ids[i]) + " overhangs its cabinet");
    }
    s->instances.push_back(inst);
  }
}

// Props: the corridor shell, then one poster per place (gt_id order: objects, shell,
// posters; poster of place k has obj_id kFirstPosterPropId + k).
void AddCorridorProps(const CorridorGeometry& g, Scene* s) {
  ObjectInstance shell;
  shell.obj_id = kCorridorPropId;
  shell.is_target = false;
  s->instances.push_back(shell);
  for (int k = 0; k < static_cast<int>(g.places.size()); ++k) {
    ObjectInstance poster;
    poster.obj_id = kFirstPosterPropId + k;
    poster.is_target = false;
    s->instances.push_back(poster);
  }
}

// One random station in front of place `pl`: world_from_cam looking at its poster.
Eigen::Isometry3d PlaceView(const PlacesOptions& o, const PlaceGeometry& pl, RandomStream& camera_rng) {
  const double hl = 0.5 * o.length;
  double a = o.angle_deg.Sample(camera_rng) * M_PI / 180;
  double d = o.distance.Sample(camera_rng);
  double du = camera_rng.Uniform(-o.offset, o.offset);
  double dz = camera_rng.Uniform(-o.offset, o.offset);
  if (o.offset_along) du = o.offset_along->Sample(camera_rng);
  if (o.offset_height) dz = o.offset_height->Sample(camera_rng);
  // Near the corridor's ends, view from the other side rather than through the end
  // wall (when the range allows it).
  const double eye_x = pl.poster_centre.x() + du * pl.along.x() + d * std::sin(a) * pl.along.x();
  const double flipped_deg = -a * 180 / M_PI;
  if (std::abs(eye_x) > hl - 0.25 && flipped_deg >= o.angle_deg.min && flipped_deg <= o.angle_deg.max) a = -a;
  const Eigen::Vector3d dir = std::cos(a) * pl.normal + std::sin(a) * pl.along;
  // Keep the eye 0.25 m inside the corridor walls (shorter distance if need be).
  d = std::min(d, (o.width - 0.25) / std::max(1e-6, std::cos(a)));
  const Eigen::Vector3d target = pl.poster_centre + du * pl.along + Eigen::Vector3d(0, 0, dz);
  // ... and 0.25 m from the corridor's ends.
  if (std::abs(dir.x()) > 1e-9) {
    const double bound = (dir.x() > 0 ? hl - 0.25 : -hl + 0.25) - target.x();
    d = std::min(d, std::max(0.3, bound / dir.x()));
  }
  // The camera is displaced with the station and looks along -dir (not re-aimed).
  const Eigen::Vector3d eye = target + d * dir;
  return LookAt(eye, target);
}

}  // namespace

Scene GeneratePlacesScene(const ScenePreset& preset, const ModelLibrary& library,
                          std::uint64_t scene_seed, std::vector<std::string>* warnings) {
  const PlacesOptions& o = preset.places;
  const CorridorGeometry g = CorridorLayout(o);
  RandomStream layout_rng(HashKey({scene_seed, 1}));
  RandomStream look_rng(HashKey({scene_seed, 2}));
  RandomStream camera_rng(HashKey({scene_seed, 3}));

  Scene s;
  s.name = preset.name + "_" + std::to_string(scene_seed);
  s.support = preset.support;  // the corridor floor
  DrawPlacesLook(preset, scene_seed, look_rng, &s);
  PlaceOnCabinets(preset, library, g, layout_rng, &s, warnings);
  AddCorridorProps(g, &s);
  // Views: pass-major so that every place is revisited (camera k = pass * places + place).
  for (int pass = 0; pass < o.views_per_place; ++pass) {
    for (int k = 0; k < static_cast<int>(g.places.size()); ++k) {
      const int index = pass * static_cast<int>(g.places.size()) + k;
      for (CameraSpec& cam : RigCameras(preset.camera, index, PlaceView(o, g.places[k], camera_rng))) {
        s.cameras.push_back(std::move(cam));
      }
    }
  }
  return s;
}

}  // namespace testbed
