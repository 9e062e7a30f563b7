#pragma once
// Built-in procedural objects (ids 1..17) and procedural textures.
//
// Every built-in model is a pure function of its recipe: no time seeds, only
// testbed::RandomStream with fixed seeds, so two calls give byte-identical meshes and
// textures. Objects are in their own frame, metres, z up, origin at the bottom centre
// (resting on z = 0).
//   ids 1-4   textured grocery boxes (own printed label on every face, texture atlas)
//   ids 5-6   labelled cans (cylinders)
//   ids 7-14  texture-minimal tools (screwdriver, e_driver, pliers, wrench, stapler,
//             block, box, wooden_plank), plain colours
//   ids 15-16 industrial parts (disc_with_holes, bracket)
//   id  17    tea_box_peach: a look-alike of the tea box (3), same geometry and label
//             but a peach flavour band (front, back) and badges (sides) (paper 003's
//             wild-berries vs peach ice tea, Fig. 4.7)
//
//   std::vector<Model> models = BuiltinModels();
//   Texture wood = ProceduralTexture("wood", 512, 7);
//
// Primitive builders are exposed for scenes (support planes, distractors) and tests.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "models/mesh.h"
#include "models/model_library.h"

namespace testbed {

std::vector<Model> BuiltinModels();

// kind in {"wood", "checker", "plain", "noise", "concrete", "carpet"}; size_px x size_px.
// Throws std::invalid_argument naming the kind and the valid list.
Texture ProceduralTexture(const std::string& kind, int size_px, std::uint64_t seed);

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
