#pragma once
// Scene export for other renderers (Blender, any glTF 2.0 viewer): a generated Scene as
// glTF 2.0 (.gltf with embedded buffers, or .glb), written by models/gltf_io.h.
//
// Layout: one root node "testbed_world" turning the testbed's z-up world into glTF's
// y-up (x stays, z -> y, y -> -z), and under it, all in world coordinates:
//   - one node per instance (props included), named "inst<k>_<model name>", its matrix
//     world_from_obj; one glTF mesh per distinct model, shared by its instances;
//   - "support_plane": the table top (a quad at z = 0 with the renderer's texture,
//     repeating every texture_scale metres);
//   - one perspective camera per rig camera (or only options.camera), named as in the
//     rig: yfov = 2 atan(height / 2 fy), aspect = (width / fx) / (height / fy); glTF
//     cameras look down -z with +y up, the testbed's (OpenCV) down +z with +y down, so the
//     node is world_from_cam x diag(1, -1, -1). The exact intrinsics are in the camera's
//     extras (fx, fy, cx, cy, width, height): a principal point off the centre has no
//     glTF field;
//   - KHR_lights_punctual for the scene's lights, in the photoreal mode's radiometric
//     units (sim/path_tracer.h): directional = irradiance pi x intensity (W/m^2), point =
//     radiant intensity pi x intensity x |position|^2 (W/sr), white; extras hold the
//     testbed intensity and the photoreal square-light size.
//   - the photoreal mode's lighting, for renderers that should match it
//     (tools/realism/cycles_render.py), as the glTF scene's extras (arrays of numbers):
//     testbed_lights (16 a light: kind 0 directional / 1 point / 2 square, position,
//     unit direction to the light, half edges u and v, linear RGB radiance, in
//     sim/path_tracer.h's units and the z-up world), testbed_environment_profile (linear
//     RGB environment radiance at elevations -90, -89, ..., 90 degrees: the environments
//     depend on elevation only), testbed_background_linear (what camera rays that miss
//     see), testbed_max_bounces, testbed_clamp_indirect;
// Materials are PBR metallic-roughness: base colour factor (linearised sRGB), the base
// colour texture as an embedded PNG, and the metallic / roughness the photoreal mode uses
// for this scene (PhotorealMaterialParams, sim/renderer_materials.h, with options.photoreal.material_seed).
//
//   WriteSceneGltf(scene, library, "out/scene.glb", SceneGltfOptions{});
#include <cstdint>
#include <filesystem>

#include "models/model_library.h"
#include "scenes/scene.h"
#include "sim/renderer.h"

namespace testbed {

struct SceneGltfOptions {
  int camera = -1;  // -1: every rig camera; else only this one
  // The photoreal settings whose materials, lights and environment are exported
  // (material_seed, light_size_m, environment, environment_scale, max_bounces).
  PhotorealOptions photoreal;
};

// Throws std::invalid_argument for a camera index out of range, std::out_of_range for a
// model id the library lacks, std::runtime_error naming the file when it cannot be written.
void WriteSceneGltf(const Scene& scene, const ModelLibrary& library,
                    const std::filesystem::path& file, const SceneGltfOptions& options = {});

}  // namespace testbed
