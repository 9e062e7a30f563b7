#pragma once
// Reading and writing meshes and textures.
//
// LoadMesh reads PLY with the project's own reader (models/ply_reader.cc: the mesh assimp
// gave, validated, 2M triangles in about a second), OBJ/MTL, STL, FBX, DAE (and whatever
// else assimp knows) through assimp and .gltf / .glb through tinygltf, and returns one
// Mesh in metres: positions are
// multiplied by `scale` (0.001 for a file in millimetres). Vertices are split at UV /
// normal seams so every per-vertex array lines up with `positions`; normals are computed
// when the file has none; every face keeps its material (diffuse / base colour and the
// diffuse / base-colour texture, read from a path relative to the model file or from
// the embedded image). glTF node transforms are applied.
//
// Writers:
//   SaveObj  - file.obj + file.mtl + one PNG per textured material beside it.
//   SaveGltf - .gltf with embedded base64 buffers and images, or .glb (by extension).
//   SavePly  - BOP-compatible PLY (x y z nx ny nz [red green blue] [texture_u texture_v],
//              face vertex_indices), in millimetres by default; a textured mesh writes
//              its (first) texture as name.png beside it and names it in a
//              "comment TextureFile name.png" header line, as BOP does.
// All functions throw std::runtime_error naming the file and the problem.
//
//   Mesh m = LoadMesh("obj_000001.ply", 0.001);   // BOP models are in mm
//   SavePly(m, "out/obj_000001.ply");             // back to mm
#include <filesystem>

#include "models/mesh.h"

namespace testbed {

Mesh LoadMesh(const std::filesystem::path& file, double scale = 1.0);

// Reads an image file (PNG, JPEG, ...) into an RGB8 texture (grey / RGBA converted).
Texture LoadTexture(const std::filesystem::path& file);
// Writes a texture as an image file (format by extension, e.g. .png).
void SaveTexture(const Texture& texture, const std::filesystem::path& file);

void SaveObj(const Mesh& mesh, const std::filesystem::path& file);
void SaveGltf(const Mesh& mesh, const std::filesystem::path& file);
void SavePly(const Mesh& mesh, const std::filesystem::path& file,
             double file_units_per_metre = 1000.0, bool binary = true);

}  // namespace testbed
