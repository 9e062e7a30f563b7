#pragma once
// Test helpers for tests/scenes: a small model library of boxes (independent of the
// built-in procedural objects) and random scenes.
#include <cmath>
#include <string>

#include "models/model_library.h"
#include "core/random.h"
#include "scenes/scene.h"

namespace testbed {
namespace scenes_test {

// An axis-aligned box mesh [lo, hi] with one material.
inline Mesh BoxMesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                             i & 4 ? hi.z() : lo.z());
  }
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) m.triangles.emplace_back(t[0], t[1], t[2]);
  m.materials.push_back(Material{});
  m.ComputeVertexNormals();
  return m;
}

// Ids 1..16 like the built-in objects: boxes of assorted sizes (metres); some have their
// origin off the bottom centre to exercise the placement maths.
inline ModelLibrary BoxLibrary(int count = 16) {
  ModelLibrary lib;
  RandomStream rng(1234);
  for (int id = 1; id <= count; ++id) {
    const Eigen::Vector3d size(rng.Uniform(0.03, 0.2), rng.Uniform(0.03, 0.12),
                               rng.Uniform(0.02, 0.25));
    Eigen::Vector3d lo(-0.5 * size.x(), -0.5 * size.y(), 0.0);
    if (id % 3 == 0) lo += Eigen::Vector3d(0.02, -0.01, -0.5 * size.z());
    Model m;
    m.id = id;
    m.name = "box_" + std::to_string(id);
    m.category = "box";
    m.source = "test";
    m.mesh = BoxMesh(lo.cast<float>(), (lo + size).cast<float>());
    m.info.min = lo;
    m.info.size = size;
    m.info.diameter = size.norm();
    lib.Add(std::move(m));
  }
  return lib;
}

inline Eigen::Matrix3d RandomRotation(RandomStream& rng) {
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  return q.normalized().toRotationMatrix();
}

inline Eigen::Isometry3d RandomPose(RandomStream& rng) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = RandomRotation(rng);
  p.translation() = Eigen::Vector3d(rng.Uniform(-2, 2), rng.Uniform(-2, 2), rng.Uniform(-2, 2));
  return p;
}

// A valid scene with every field away from its default, drawn from `seed`.
inline Scene RandomScene(std::uint64_t seed) {
  RandomStream rng(seed);
  Scene s;
  s.name = "scene_" + std::to_string(seed) + (seed % 2 ? " with \"quotes\" / ~" : "");
  const int n = rng.UniformInt(0, 6);
  for (int i = 0; i < n; ++i) {
    ObjectInstance inst;
    inst.obj_id = rng.UniformInt(1, 500);
    inst.world_from_obj = RandomPose(rng);
    inst.is_target = rng.Uniform() < 0.7;
    s.instances.push_back(inst);
  }
  s.support.enabled = rng.Uniform() < 0.8;
  s.support.size_x = rng.Uniform(0.1, 10);
  s.support.size_y = rng.Uniform(0.1, 10);
  s.support.texture = rng.Uniform() < 0.5 ? "checker" : "textures/some file.png";
  s.support.color = Eigen::Vector3f(static_cast<float>(rng.Uniform()),
                                    static_cast<float>(rng.Uniform()),
                                    static_cast<float>(rng.Uniform()));
  s.support.texture_scale = rng.Uniform(0.01, 3);
  s.background = Eigen::Vector3f(static_cast<float>(rng.Uniform()), 0.1f, 1.0f);
  s.lights.clear();
  const int nl = rng.UniformInt(0, 3);
  for (int i = 0; i < nl; ++i) {
    Light l;
    l.type = rng.Uniform() < 0.5 ? Light::Type::kDirectional : Light::Type::kPoint;
    l.direction = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal() - 3);
    if (rng.Uniform() < 0.5) l.position = Eigen::Vector3d(rng.Normal(), rng.Normal(), 2);
    l.intensity = rng.Uniform(0, 2);
    s.lights.push_back(l);
  }
  s.ambient = rng.Uniform(0, 1);
  s.shadows = rng.Uniform() < 0.5;
  const int nc = rng.UniformInt(0, 4);
  for (int i = 0; i < nc; ++i) {
    CameraSpec c;
    c.name = "cam_" + std::to_string(i);
    c.sensor = i % 2 ? "kinect_v1" : "ideal";
    c.intrinsics.width = rng.UniformInt(1, 4000);
    c.intrinsics.height = rng.UniformInt(1, 3000);
    c.intrinsics.fx = rng.Uniform(10, 3000);
    c.intrinsics.fy = rng.Uniform(10, 3000);
    c.intrinsics.cx = rng.Uniform(-10, 4000);
    c.intrinsics.cy = rng.Uniform(-10, 3000);
    c.world_from_cam = RandomPose(rng);
    c.min_depth_m = rng.Uniform(0, 1);
    c.max_depth_m = c.min_depth_m + rng.Uniform(0.001, 20);
    s.cameras.push_back(c);
  }
  return s;
}

}  // namespace scenes_test
}  // namespace testbed
