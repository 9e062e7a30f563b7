#pragma once
// Paper 004's nine shop-floor items (SHAREWORK, Table 3) as procedural models, ids 50-58,
// at their real sizes (metres, z up, origin at the bottom centre, resting on z = 0 the way
// they lie on the table): 50 bar, 51 clamp, 52 silicone gun, 53 hammer, 54 drill (standing
// on its battery), 55 tongs, 56 rotary disk, 57 rotary table lower assembly (LA), 58 full
// rotary table (LA with the disk on top). Plain colours, no texture: the pipeline segments
// by geometry. Pure functions of their recipes (no random draws).
//
//   for (Model& m : ShareworkItems()) models.push_back(std::move(m));  // BuiltinModels()
#include <vector>

#include "models/model_library.h"

namespace testbed {

inline constexpr int kShareworkFirstItemId = 50;
inline constexpr int kShareworkLastItemId = 58;

// The nine items in id order; model info (diameter, box) is left to the caller.
std::vector<Model> ShareworkItems();

}  // namespace testbed
