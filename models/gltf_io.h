#pragma once
// A glTF 2.0 scene of several meshes, written through tinygltf (models/gltf_io.cc, the
// writer behind SaveGltf): one glTF mesh per Mesh (one primitive per material in use,
// PBR metallic-roughness materials, base-colour textures embedded as PNG), nodes that
// place meshes, perspective cameras and KHR_lights_punctual lights, all children of one
// root node (e.g. the z-up to y-up turn). Plain data, no tinygltf in this header;
// sim/scene_gltf.h fills it from a testbed Scene.
//
//   GltfScene g;
//   g.meshes.push_back({"box", &mesh, {{0.0f, 0.7f}}});
//   g.nodes.push_back({"box_0", 0, -1, -1, world_from_obj});
//   SaveGltfScene(g, "out/scene.glb");   // .gltf (buffers embedded) or .glb by extension
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "models/mesh.h"

namespace testbed {

struct GltfScene {
  struct MeshRef {
    std::string name;
    const Mesh* mesh = nullptr;
    // (metallic, roughness) per mesh material; empty: 0 and 0.8 (SaveGltf's defaults).
    std::vector<std::pair<float, float>> metallic_roughness;
  };
  struct Node {
    std::string name;
    int mesh = -1;    // index into meshes, or -1
    int camera = -1;  // index into cameras, or -1 (glTF cameras look down -z, +y up)
    int light = -1;   // index into lights, or -1 (directional lights shine down -z)
    Eigen::Matrix4d parent_from_node = Eigen::Matrix4d::Identity();
  };
  struct Camera {
    std::string name;
    double yfov_rad = 0.8;
    double aspect = 4.0 / 3.0;  // width / height of the field of view
    double znear_m = 0.05, zfar_m = 10.0;
    std::vector<std::pair<std::string, double>> extras;  // e.g. the exact intrinsics
  };
  struct Light {
    std::string name;
    std::string type = "directional";  // or "point"
    Eigen::Vector3d color = Eigen::Vector3d::Ones();  // linear RGB
    double intensity = 1.0;  // directional: lux, point: candela (KHR_lights_punctual)
    std::vector<std::pair<std::string, double>> extras;
  };
  std::string generator = "testbed";
  std::string root_name = "root";
  Eigen::Matrix4d root_matrix = Eigen::Matrix4d::Identity();
  std::vector<MeshRef> meshes;
  std::vector<Node> nodes;  // children of the root, in this order
  std::vector<Camera> cameras;
  std::vector<Light> lights;
  // The glTF scene's extras: named arrays of numbers (e.g. what a renderer needs to match
  // the testbed's lighting, sim/scene_gltf.h).
  std::vector<std::pair<std::string, std::vector<double>>> scene_extras;
};

// Writes `scene` (meshes checked as SaveGltf does); throws std::runtime_error naming the
// file and the problem.
void SaveGltfScene(const GltfScene& scene, const std::filesystem::path& file);

}  // namespace testbed
