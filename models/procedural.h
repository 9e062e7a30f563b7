#pragma once
// The catalogue of built-in procedural objects (ids 1..58).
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
//   ids 18-49 paper 002's shape catalogue in four geometric groups (models/shape_catalogue.h)
//   ids 50-58 paper 004's shop-floor items at their real sizes (models/sharework_items.h)
//
//   std::vector<Model> models = BuiltinModels();
//   Texture wood = ProceduralTexture("wood", 512, 7);
//
// The built-in models are made of the mesh primitives (primitives.h), their labels are
// drawn by models/label_art.cc and the procedural textures are in textures.h (both
// headers are included here for the users of the earlier single header).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "models/mesh.h"
#include "models/model_library.h"
#include "models/primitives.h"
#include "models/textures.h"

namespace testbed {

std::vector<Model> BuiltinModels();

// A model made in code (source "builtin"): `mesh` under `id`, `name` and `category`; not
// textured unless the caller says so; ModelLibrary::Add fills its info.
Model BuiltinModel(int id, std::string name, std::string category, Mesh mesh);

}  // namespace testbed
