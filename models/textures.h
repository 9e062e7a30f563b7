#pragma once
// Procedural textures (support planes, floors, walls): tileable images drawn from value
// noise with a seeded RandomStream, a pure function of (kind, size, seed).
//
//   Texture wood = ProceduralTexture("wood", 512, 7);
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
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
// Inline: the renderer's shading loop calls it per hit.
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
inline Eigen::Vector3f SampleBilinear(const Texture& tex, float u, float v) {
  if (!std::isfinite(u) || !std::isfinite(v)) return Eigen::Vector3f(1.f, 1.f, 1.f);
  const int w = tex.width, h = tex.height;
  const float x = u * static_cast<float>(w) - 0.5f;
  const float y = (1.f - v) * static_cast<float>(h) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float ax = x - fx, ay = y - fy;
  const auto wrap = [](long i, int n) {
    if (i >= 0 && i < n) return static_cast<int>(i);
    const long r = i % n;
    return static_cast<int>(r < 0 ? r + n : r);
  };
  const long ix = static_cast<long>(fx), iy = static_cast<long>(fy);
  const int x0 = wrap(ix, w), x1 = wrap(ix + 1, w), y0 = wrap(iy, h), y1 = wrap(iy + 1, h);
  const std::uint8_t* r0 = tex.rgb.data() + static_cast<std::size_t>(y0) * w * 3;
  const std::uint8_t* r1 = tex.rgb.data() + static_cast<std::size_t>(y1) * w * 3;
  Eigen::Vector3f out;
  for (int c = 0; c < 3; ++c) {
    const float p00 = r0[3 * x0 + c], p10 = r0[3 * x1 + c];
    const float p01 = r1[3 * x0 + c], p11 = r1[3 * x1 + c];
    out[c] = ((1.f - ay) * ((1.f - ax) * p00 + ax * p10) +
              ay * ((1.f - ax) * p01 + ax * p11)) / 255.f;
  }
  return out;
}

// Trilinear lookup: level of detail lod = log2(footprint_texels), the pixel footprint
// measured in level-0 texels. footprint_texels <= 1 is exactly SampleBilinear(level 0),
// so magnified textures keep their bytes; lod past the last level uses the 1 x 1 level.
inline Eigen::Vector3f SampleTrilinear(const MipPyramid& mips, float u, float v,
                                       float footprint_texels) {
  if (!mips.base) return Eigen::Vector3f(1.f, 1.f, 1.f);
  if (!(footprint_texels > 1.0f)) return SampleBilinear(*mips.base, u, v);
  const int last = mips.Levels() - 1;
  // log2 from the float's exponent and a quadratic in its mantissa (|error| < 0.01 level).
  std::uint32_t bits;
  std::memcpy(&bits, &footprint_texels, sizeof bits);
  const int exponent = static_cast<int>((bits >> 23) & 0xFFu) - 127;
  bits = (bits & 0x7FFFFFu) | 0x3F800000u;
  float mant;
  std::memcpy(&mant, &bits, sizeof mant);
  const float m1 = mant - 1.0f;  // [0, 1)
  const float log2_fp = static_cast<float>(exponent) + m1 * (1.3465f - 0.3465f * m1);
  const float lod = std::min(static_cast<float>(last), log2_fp);
  const int k0 = std::min(last, static_cast<int>(lod));
  const float a = lod - static_cast<float>(k0);
  // Within 1/32 of a level: the nearer level alone (invisible, saves the second lookup).
  if (k0 == last || a < 1.0f / 32) return SampleBilinear(mips.Level(k0), u, v);
  if (a > 31.0f / 32) return SampleBilinear(mips.Level(k0 + 1), u, v);
  const Eigen::Vector3f c0 = SampleBilinear(mips.Level(k0), u, v);
  return (1.0f - a) * c0 + a * SampleBilinear(mips.Level(k0 + 1), u, v);
}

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
