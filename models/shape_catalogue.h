#pragma once
// Paper 002's object set: 45 models in the paper's four geometric groups (geometrically
// complex / concave, convex, cylindrical, flat or box-shaped). The paper scanned 45 real
// objects; the testbed assembles its set from three sources, each model tagged with its
// group:
//   ids 18-49  32 new procedural shapes made here (metres, z up, origin at the bottom
//              centre, resting on z = 0; plain colours: the descriptors read geometry
//              only). Their `category` is the group name. The paper's nine sample objects
//              of Fig. 6 have stand-ins among them: Angel 18, Birds 19 (complex), Neutral
//              26, Pringles 27, Hand soap 28 (cylindrical), Button 34, Brake disc 35,
//              PSU 36 (flat or box-shaped); the paper's Rabbit is the Stanford bunny (302).
//   ids 1-16   the built-in table-top objects (procedural.h), grouped by shape (boxes
//              and blocks are "flat or box-shaped", as the paper's PSU).
//   real scans the Stanford bunny (302) stands in for the paper's Rabbit; the YCB scans and
//              the avocado are grouped too (for other presets), T-LESS is not.
// `PaperShapeGroup` answers for all of them (by name, so a library with other ids keeps
// the tags); `PaperObjectSet` lists the set the preset `p002_dataset` draws from.
//
//   for (Model& m : ShapeCatalogue()) models.push_back(std::move(m));   // BuiltinModels()
//   ShapeGroup g = PaperShapeGroup("stanford_bunny");                     // kComplex
#include <optional>
#include <string>
#include <vector>

#include "models/model_library.h"

namespace testbed {

inline constexpr int kShapeCatalogueFirstId = 18;
inline constexpr int kShapeCatalogueLastId = 49;

enum class ShapeGroup { kComplex, kConvex, kCylindrical, kFlat };

// "complex", "convex", "cylindrical", "flat_or_box" (the paper's "flat or box shaped").
std::string ShapeGroupName(ShapeGroup g);
// The group of a model of paper 002's set, by model name; nullopt for other models.
std::optional<ShapeGroup> PaperShapeGroup(const std::string& model_name);
// The names of paper 002's object set (45 or more: catalogue, built-ins 1-16, real
// scans), in id order of their usual library ids.
const std::vector<std::string>& PaperObjectSet();

// The 32 procedural shapes, ids 18-49 in order; model info is left to the caller.
std::vector<Model> ShapeCatalogue();

}  // namespace testbed
