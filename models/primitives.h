#pragma once
// Mesh primitives: boxes, cylinders, extruded polygons with holes (ear clipping) and
// single-colour materials, in metres. The built-in models (procedural.h), the props of
// the scenes (scenes/props.h), support planes and tests build on them.
//
//   Mesh box = MakeBox(Eigen::Vector3f(0.2f, 0.1f, 0.05f));   // centred at the origin
//   Mesh disc = ExtrudePolygon(CirclePolygon({0, 0}, 0.05f, 48), {}, 0.f, 0.01f);
#include <array>
#include <vector>

#include "models/mesh.h"

namespace testbed {

// A closed 2D polygon, counter-clockwise, in metres (no repeated last point).
using Polygon2 = std::vector<Eigen::Vector2f>;

// Axis-aligned box of extents `size` (x, y, z), centred at the origin, one material.
// When `face_uv_rects` is given, face k (order +x, -x, +y, -y, +z, -z) gets UVs into
// the rectangle {u0, v0, u1, v1} of an atlas, image upright when the face is seen
// from outside (for the side faces: z up).
Mesh MakeBox(const Eigen::Vector3f& size,
             const std::array<Eigen::Vector4f, 6>* face_uv_rects = nullptr);
// Cylinder about z from z = 0 to z = height, `segments` around; side UVs u = angle / 2pi
// in [u0,u1] x [v0,v1] of `side_uv` and caps mapped into `cap_uv` when given.
Mesh MakeCylinder(float radius, float height, int segments,
                  const Eigen::Vector4f* side_uv = nullptr,
                  const Eigen::Vector4f* top_uv = nullptr,
                  const Eigen::Vector4f* bottom_uv = nullptr);
// Extrudes a polygon with holes (outer CCW, holes in any orientation) along z from
// z0 to z1; flat-shaded sides, caps triangulated by ear clipping.
Mesh ExtrudePolygon(const Polygon2& outer, const std::vector<Polygon2>& holes, float z0,
                    float z1);
// Triangulates a simple polygon with holes by bridging holes into the outer ring and ear
// clipping. Returns triangles (CCW) indexing into `points_out` (outer then holes).
std::vector<Eigen::Vector3i> TriangulatePolygon(const Polygon2& outer,
                                                const std::vector<Polygon2>& holes,
                                                std::vector<Eigen::Vector2f>* points_out);
// A circle / rounded shape helper: `n` points CCW.
Polygon2 CirclePolygon(const Eigen::Vector2f& centre, float radius, int n);

// Sets every material of `mesh` to one colour (sRGB in [0, 1]) without texture.
void SetSingleColor(Mesh* mesh, const Eigen::Vector3f& color);

}  // namespace testbed
