#pragma once
// Triangle meshes with per-vertex normals and UVs, per-face materials and textures.
//
// A Mesh is plain data in the object frame, in metres. Loaders (model_io.h) split
// vertices at UV / normal seams so that every per-vertex array has the same length
// as `positions`. Textures are 8-bit sRGB RGB images, row 0 at the top of the
// image (v = 1 in glTF / OBJ convention); Texture::Sample takes (u, v) with v up.
//
// Typical use:
//   Mesh m = LoadMesh("box.obj", /*scale=*/1.0);       // model_io.h
//   m.ComputeVertexNormals();                          // if the file had none
//   Eigen::AlignedBox3f box = m.BoundingBox();
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace testbed {

// An RGB8 image used as a base-colour texture.
struct Texture {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3 bytes, row-major, R, G, B

  bool empty() const { return width <= 0 || height <= 0; }
  // Bilinear lookup with wrap-around; u to the right, v up (v = 1 is row 0).
  // Returns the colour in [0, 1] per channel (sRGB-encoded values / 255).
  Eigen::Vector3f Sample(float u, float v) const;
};

struct Material {
  std::string name;
  Eigen::Vector3f base_color{0.8f, 0.8f, 0.8f};  // sRGB in [0, 1]; multiplies the texture
  std::shared_ptr<const Texture> texture;        // null: untextured
  // Near-infrared reflectance in [0, 1] seen by active depth sensors (structured light,
  // ToF); < 0: the linear luminance of the albedo (base colour x texture).
  float ir_reflectance = -1.0f;
  // Physically based parameters (glTF 2.0 pbrMetallicRoughness) for the photoreal colour
  // mode, in [0, 1]; < 0: not given, drawn per scene from the kind's range.
  float metallic = -1.0f;
  float roughness = -1.0f;
  // "cardboard", "painted_metal", "bare_metal", "plastic", "rubber", "wood"
  // (MaterialKindOf, models/textures.h); "": from the model's category.
  std::string kind;
};

struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // metres, object frame
  std::vector<Eigen::Vector3f> normals;    // unit, per vertex (same size as positions)
  std::vector<Eigen::Vector2f> uvs;        // per vertex, or empty
  std::vector<Eigen::Vector3f> colors;     // per-vertex colour in [0, 1], or empty
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from outside
  std::vector<int> face_material;          // per triangle index into materials, or empty (all 0)
  std::vector<Material> materials;         // at least one once the mesh is valid

  std::size_t NumTriangles() const { return triangles.size(); }
  int MaterialOf(std::size_t face) const {
    return face_material.empty() ? 0 : face_material[face];
  }
  // Area-weighted vertex normals from the faces (overwrites `normals`).
  void ComputeVertexNormals();
  Eigen::AlignedBox3f BoundingBox() const;
  // Appends `other` (indices and material ids shifted), transformed by `this_from_other`.
  void Append(const Mesh& other,
              const Eigen::Isometry3f& this_from_other = Eigen::Isometry3f::Identity());
  // Scales positions in place (e.g. mm -> m with 0.001).
  void Scale(float s);
  // Checks sizes and index ranges; returns false and fills `error` on the first problem.
  bool IsValid(std::string* error) const;
};

// One level of midpoint subdivision: every triangle becomes four through its edge
// midpoints (shared between the edge's two triangles); normals, uvs and colours are
// interpolated (normals renormalised), materials kept. The surface is the same (flat
// subdivision), so an image of it is too: 4x the triangles, the same picture.
Mesh SubdivideMidpoint(const Mesh& mesh);

}  // namespace testbed
