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

// A texture name (support planes, presets' support_textures) is either an image path,
// when it has a path separator or an extension ("assets/textures/oak.png"), or a
// procedural kind ("wood").
bool IsTextureImagePath(const std::string& name);
// "" when `name` is an image path or a procedural kind; else the reason, e.g.
// "unknown texture kind \"zzz\" (valid: wood, checker, ...; or an image path)".
// Scene and preset readers call it so a bad kind fails at parse, naming the field.
std::string TextureNameError(const std::string& name);
// The texture `name` names: the image file (LoadTexture), or the procedural kind drawn at
// size_px and seed.
Texture NamedTexture(const std::string& name, int size_px, std::uint64_t seed);

}  // namespace testbed
