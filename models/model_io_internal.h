#pragma once
// PRIVATE to models/*.cc: what the mesh readers and writers of model_io.h share (the
// assimp reader in assimp_reader.cc, glTF in gltf_io.cc, OBJ / PLY / textures in
// model_io.cc). OpenCV types appear here, so public headers never include it.
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "models/mesh.h"

namespace testbed {
namespace models_internal {

// Throws std::runtime_error "FILE: what".
[[noreturn]] void Fail(const std::filesystem::path& file, const std::string& what);
std::string Lower(std::string s);
std::string Trim(const std::string& s);

// Copies an RGB8 image (CV_8UC3, RGB order) into a Texture.
Texture TextureFromRgbMat(const cv::Mat& rgb);
// Any OpenCV image (grey, BGR, BGRA; 8 or 16 bit) as an RGB8 texture, and back (BGR).
Texture TextureFromMat(const cv::Mat& img);
cv::Mat MatFromTexture(const Texture& t);

// sRGB <-> linear of one channel in [0, 1].
float SrgbToLinear(float c);
float LinearToSrgb(float c);

// Replaces missing / zero / non-finite normals by area-weighted ones.
void RepairNormals(Mesh* mesh);

// Creates the parent folder of `file`; fails (Fail) on an invalid mesh.
void EnsureParent(const std::filesystem::path& file);
void CheckMesh(const Mesh& mesh, const std::filesystem::path& file);

// A texture named by a model file (relative to its folder, or by file name beside it);
// fails naming the model and `material` when it does not exist.
std::filesystem::path TextureBeside(const std::filesystem::path& model, const std::string& name,
                                    const std::string& material);

// assimp's JoinIdenticalVertices (JoinVerticesProcess.cpp), which took 13 of the 27 s a
// 2M-triangle OBJ took, as a hash: the `used` vertices in order, each joined into the first
// earlier one at exactly the same position (assimp: within a few float steps) whose other
// channels each differ by a squared distance of at most 1e-10 (assimp's 1e-5 epsilon).
// Channel 0 is the position (3 floats); vertex v's values of a channel start at
// data + v * stride.
struct VertexChannel {
  const float* data;
  int comps;
  std::size_t stride;
};
struct JoinedVertices {
  std::vector<unsigned> first;  // per joined vertex: its first file vertex
  std::vector<int> remap;       // per file vertex: its joined vertex (-1: unused)
};
JoinedVertices JoinVertices(const std::vector<VertexChannel>& channels, const std::vector<char>& used);

// The readers behind LoadMesh (positions times `scale`).
// `assimp_join`: assimp's own JoinIdenticalVertices (slow; for comparison) instead of the
// exact hash join.
Mesh LoadWithAssimp(const std::filesystem::path& file, double scale, bool assimp_join = false);
Mesh LoadWithTinyGltf(const std::filesystem::path& file, double scale);
// The native PLY reader (ply_reader.cc): validates the whole file, then returns what
// LoadWithAssimp returns for it (differences in ply_reader.cc's opening comment).
Mesh LoadPly(const std::filesystem::path& file, double scale);
// The native OBJ / MTL reader (obj_reader.cc): validates the whole file, then returns what
// LoadWithAssimp returns for it (differences in obj_reader.cc's opening comment).
Mesh LoadObj(const std::filesystem::path& file, double scale);
// assimp's split of a quad (TriangulateProcess.cpp): the corner its two triangles fan from
// (the first whose angle exceeds 180 degrees, else 0).
int QuadSplitCorner(const Eigen::Vector3f q[4]);

}  // namespace models_internal
}  // namespace testbed
