#pragma once
// Procedural textures (support planes, floors, walls): tileable images drawn from value
// noise with a seeded RandomStream, a pure function of (kind, size, seed).
//
//   Texture wood = ProceduralTexture("wood", 512, 7);
#include <cstdint>
#include <string>

#include "models/mesh.h"

namespace testbed {

// kind in {"wood", "checker", "plain", "noise", "concrete", "carpet"}; size_px x size_px.
// Throws std::invalid_argument naming the kind and the valid list.
Texture ProceduralTexture(const std::string& kind, int size_px, std::uint64_t seed);

}  // namespace testbed
