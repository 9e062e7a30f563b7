#pragma once
// Procedural textures (support planes, floors, walls): tileable images drawn from value
// noise with a seeded RandomStream, a pure function of (kind, size, seed).
//
//   Texture wood = ProceduralTexture("wood", 512, 7);
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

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

// A mip pyramid of a texture for trilinear filtering: level 0 is the texture itself,
// level k + 1 is level k averaged over 2 x 2 texels (odd sizes wrap), down to 1 x 1.
struct MipPyramid {
  std::shared_ptr<const Texture> base;  // level 0
  std::vector<Texture> coarser;         // levels 1, 2, ...
  int Levels() const { return base ? 1 + static_cast<int>(coarser.size()) : 0; }
  const Texture& Level(int k) const { return k == 0 ? *base : coarser[k - 1]; }
};
MipPyramid BuildMipPyramid(std::shared_ptr<const Texture> texture);

// Bilinear lookup in one level with wrap-around, the arithmetic of Texture::Sample
// (texel centres at (i + 0.5) / width, v up); [0, 1] per channel. Non-finite (u, v): 1.
Eigen::Vector3f SampleBilinear(const Texture& level, float u, float v);
// Trilinear lookup: level of detail lod = log2(footprint_texels), the pixel footprint
// measured in level-0 texels. footprint_texels <= 1 is exactly SampleBilinear(level 0),
// so magnified textures keep their bytes; lod past the last level uses the 1 x 1 level.
Eigen::Vector3f SampleTrilinear(const MipPyramid& mips, float u, float v,
                                float footprint_texels);

// Physically based material parameters of a material kind (cardboard, painted_metal,
// bare_metal, plastic, rubber, wood): ranges the photoreal renderer draws from per scene
// (BlenderProc-style material randomisation).
struct MaterialKindRange {
  float metallic_min, metallic_max;
  float roughness_min, roughness_max;
};
// Throws std::invalid_argument naming the kind and the valid list.
MaterialKindRange MaterialKindOf(const std::string& kind);
// The kind of a built-in model of `category` (box -> cardboard, can -> painted_metal, ...).
std::string MaterialKindOfCategory(const std::string& category);

}  // namespace testbed
