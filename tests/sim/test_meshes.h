#pragma once
// Meshes and models of the renderer tests: a quad in the z = 0 plane and a model wrapper
// (boxes come from models/primitives.h, MakeBox).
#include <Eigen/Core>
#include <string>
#include <utility>

#include "models/mesh.h"
#include "models/model_library.h"
#include "models/procedural.h"

namespace testbed {
namespace test_meshes {

// sx x sy quad centred on the origin in the z = 0 plane, normal +z, UVs over [0, 1]^2,
// one default material.
inline Mesh Quad(float sx, float sy) {
  Mesh m;
  m.positions = {{-sx / 2, -sy / 2, 0}, {sx / 2, -sy / 2, 0}, {sx / 2, sy / 2, 0}, {-sx / 2, sy / 2, 0}};
  m.normals.assign(4, Eigen::Vector3f::UnitZ());
  m.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.materials = {Material{}};
  return m;
}

// A built-in test model "test_ID" holding `mesh`.
inline Model MakeModel(int id, Mesh mesh) {
  return BuiltinModel(id, "test_" + std::to_string(id), "test", std::move(mesh));
}

}  // namespace test_meshes
}  // namespace testbed
