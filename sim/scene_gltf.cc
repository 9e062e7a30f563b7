// Scene export as glTF 2.0 (sim/scene_gltf.h).
#include "sim/scene_gltf.h"

#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/gltf_io.h"
#include "sim/renderer.h"
#include "sim/renderer_materials.h"

namespace testbed {
namespace {

constexpr double kPi = 3.14159265358979323846;

// glTF's y-up frame from the testbed's z-up world.
Eigen::Matrix4d GltfFromWorld() {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m(0, 0) = 1;
  m(1, 2) = 1;
  m(2, 1) = -1;
  m(3, 3) = 1;
  return m;
}

// The support plane as the renderer draws it: a quad at z = 0, uv = position / scale.
Mesh SupportMesh(const SupportPlane& sp) {
  Mesh m;
  const float hx = static_cast<float>(sp.size_x / 2), hy = static_cast<float>(sp.size_y / 2);
  const float scale = static_cast<float>(sp.texture_scale > 0 ? sp.texture_scale : 1.0);
  m.positions = {{-hx, -hy, 0}, {hx, -hy, 0}, {hx, hy, 0}, {-hx, hy, 0}};
  m.normals.assign(4, Eigen::Vector3f::UnitZ());
  for (const Eigen::Vector3f& p : m.positions) m.uvs.emplace_back(p.x() / scale, p.y() / scale);
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  Material mat;
  mat.name = "support_" + sp.texture;
  mat.base_color = sp.color;
  mat.texture = SupportPlaneTexture(sp.texture);
  m.materials.push_back(mat);
  return m;
}

GltfScene::Camera CameraOf(const CameraSpec& c) {
  const CameraIntrinsics& k = c.intrinsics;
  GltfScene::Camera g;
  g.name = c.name;
  g.yfov_rad = 2 * std::atan(k.height / (2 * k.fy));
  g.aspect = (k.width / k.fx) / (k.height / k.fy);
  g.znear_m = c.min_depth_m;
  g.zfar_m = c.max_depth_m;
  g.extras = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy},
              {"width", k.width}, {"height", k.height}};
  return g;
}

// A rotation whose -z column is `dir` (unit).
Eigen::Matrix3d FacingDown(const Eigen::Vector3d& dir) {
  const Eigen::Vector3d z = -dir;
  const Eigen::Vector3d a = std::abs(z.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = a.cross(z).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

void AddLights(const Scene& scene, const SceneGltfOptions& options, GltfScene* g) {
  for (std::size_t k = 0; k < scene.lights.size(); ++k) {
    const Light& l = scene.lights[k];
    GltfScene::Light gl;
    GltfScene::Node node;
    gl.name = node.name = "light" + std::to_string(k);
    gl.extras = {{"testbed_intensity", l.intensity}, {"testbed_size_m", options.photoreal.light_size_m}};
    if (l.type == Light::Type::kDirectional) {
      gl.type = "directional";
      gl.intensity = kPi * l.intensity;
      const Eigen::Vector3d d = l.direction.norm() > 0 ? Eigen::Vector3d(l.direction.normalized())
                                                       : Eigen::Vector3d(-Eigen::Vector3d::UnitZ());
      node.parent_from_node.topLeftCorner<3, 3>() = FacingDown(d);
      node.parent_from_node.topRightCorner<3, 1>() = 2.0 * -d;  // placed for viewers only
    } else {
      gl.type = "point";
      gl.intensity = kPi * l.intensity * std::max(1e-6, l.position.squaredNorm());
      node.parent_from_node.topRightCorner<3, 1>() = l.position;
    }
    node.light = static_cast<int>(g->lights.size());
    g->lights.push_back(gl);
    g->nodes.push_back(node);
  }
}

// The path tracer's lights, environment and background as the scene's extras.
void AddPhotorealLighting(const Scene& scene, const PhotorealOptions& po, GltfScene* g) {
  std::vector<double> lights;
  for (const pt::Light& l : PhotorealLights(scene, po)) {
    lights.push_back(l.kind == pt::Light::Kind::kDirectional ? 0 : l.kind == pt::Light::Kind::kPoint ? 1 : 2);
    for (const Eigen::Vector3f* v : {&l.position, &l.to_light, &l.edge_u, &l.edge_v, &l.radiance})
      lights.insert(lights.end(), v->data(), v->data() + 3);
  }
  const pt::Environment env = PhotorealEnvironment(scene, po);
  std::vector<double> profile;
  for (int e = -90; e <= 90; ++e) {
    const double a = e * kPi / 180;
    const Eigen::Vector3f r = env.Radiance(Eigen::Vector3f(static_cast<float>(std::cos(a)), 0.0f,
                                                           static_cast<float>(std::sin(a))));
    profile.insert(profile.end(), r.data(), r.data() + 3);
  }
  std::vector<double> background;
  for (int c = 0; c < 3; ++c) background.push_back(pt::SrgbToLinear(static_cast<float>(scene.background[c])));
  g->scene_extras = {{"testbed_lights", lights},
                     {"testbed_environment_profile", profile},
                     {"testbed_background_linear", background},
                     {"testbed_max_bounces", {static_cast<double>(po.max_bounces)}},
                     {"testbed_clamp_indirect", {static_cast<double>(pt::Settings{}.clamp_indirect)}}};
}

}  // namespace

void WriteSceneGltf(const Scene& scene_in, const ModelLibrary& library,
                    const std::filesystem::path& file, const SceneGltfOptions& options) {
  if (options.camera < -1 || options.camera >= static_cast<int>(scene_in.cameras.size())) {
    throw std::invalid_argument("camera " + std::to_string(options.camera) + " out of range (scene has " +
                                std::to_string(scene_in.cameras.size()) + " cameras)");
  }
  const int frame = options.camera >= 0 ? scene_in.cameras[options.camera].frame : 0;
  const Scene scene = SceneAtFrame(scene_in, frame);
  GltfScene g;
  g.generator = "testbed export-scene";
  g.root_name = "testbed_world";
  g.root_matrix = GltfFromWorld();
  std::vector<std::shared_ptr<const Model>> models;  // keeps the meshes alive
  std::map<int, int> mesh_of_id;
  for (std::size_t k = 0; k < scene.instances.size(); ++k) {
    const ObjectInstance& inst = scene.instances[k];
    auto it = mesh_of_id.find(inst.obj_id);
    if (it == mesh_of_id.end()) {
      models.push_back(library.Get(inst.obj_id));
      const Model& model = *models.back();
      GltfScene::MeshRef ref{model.name, &model.mesh, {}};
      for (std::size_t m = 0; m < model.mesh.materials.size(); ++m) {
        ref.metallic_roughness.push_back(
            PhotorealMaterialParams(scene, model, static_cast<int>(m), options.photoreal.material_seed));
      }
      it = mesh_of_id.emplace(inst.obj_id, static_cast<int>(g.meshes.size())).first;
      g.meshes.push_back(ref);
    }
    g.nodes.push_back({"inst" + std::to_string(k) + "_" + g.meshes[it->second].name, it->second, -1, -1,
                       inst.world_from_obj.matrix()});
  }
  Mesh support;
  if (scene.support.enabled && scene.support.size_x > 0 && scene.support.size_y > 0) {
    support = SupportMesh(scene.support);
    g.meshes.push_back({"support_plane", &support, {PhotorealSupportParams(scene, options.photoreal.material_seed)}});
    g.nodes.push_back({"support_plane", static_cast<int>(g.meshes.size()) - 1, -1, -1,
                       Eigen::Matrix4d::Identity()});
  }
  Eigen::Matrix4d gl_from_cv = Eigen::Matrix4d::Identity();
  gl_from_cv(1, 1) = gl_from_cv(2, 2) = -1;
  for (std::size_t c = 0; c < scene.cameras.size(); ++c) {
    if (options.camera >= 0 && static_cast<int>(c) != options.camera) continue;
    g.nodes.push_back({scene.cameras[c].name, -1, static_cast<int>(g.cameras.size()), -1,
                       scene.cameras[c].world_from_cam.matrix() * gl_from_cv});
    g.cameras.push_back(CameraOf(scene.cameras[c]));
  }
  AddLights(scene, options, &g);
  AddPhotorealLighting(scene, options.photoreal, &g);
  SaveGltfScene(g, file);
}

}  // namespace testbed
