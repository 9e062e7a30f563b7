#pragma once
// What the renderer draws, for other renderers (scene export, sim/scene_gltf.h): the
// support plane's texture, and the metallic / roughness the photoreal mode gives
// material `material` of `model` in `scene` (the material's own values, else drawn from
// its kind's range with (material_seed, scene name, model id, material)) and the support
// plane; the photoreal mode's lights and environment for a scene. Defined in
// sim/renderer.cc. A header of its own so that sim/renderer.h, which most of the project
// includes, does not change with them.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/path_tracer.h"
#include "sim/renderer.h"

namespace testbed {

std::shared_ptr<const Texture> SupportPlaneTexture(const std::string& name);
std::pair<float, float> PhotorealMaterialParams(const Scene& scene, const Model& model,
                                                int material, std::uint64_t material_seed);
std::pair<float, float> PhotorealSupportParams(const Scene& scene, std::uint64_t material_seed);
// The path tracer's lights: the scene's lights in its units (point lights as squares of
// options.light_size_m unless 0), or the 1-3 random square lights of a scene without.
std::vector<pt::Light> PhotorealLights(const Scene& scene, const PhotorealOptions& options);
// The environment light: options.environment's shape x Scene::ambient x environment_scale.
pt::Environment PhotorealEnvironment(const Scene& scene, const PhotorealOptions& options);

}  // namespace testbed
