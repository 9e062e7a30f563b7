// The assimp reader behind LoadMesh (STL, FBX, DAE, ...; OBJ and PLY have native readers,
// obj_reader.cc and ply_reader.cc, compared with this one in tests/models/ply_reader_test.cc):
// materials and textures (embedded or beside the model), the node graph with its transforms.
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "models/image_decode.h"
#include "models/model_io.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace models_internal {
namespace fs = std::filesystem;
namespace {

// Finds "comment TextureFile name" in a PLY header.
std::string PlyTextureFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  for (int i = 0; i < 200 && std::getline(in, line); ++i) {
    line = Trim(line);
    if (line == "end_header") break;
    const std::string key = "comment TextureFile ";
    if (line.rfind(key, 0) == 0) return Trim(line.substr(key.size()));
  }
  return {};
}


// ---------------------------------------------------------------------------------------
// assimp
class TextureCache {
 public:
  std::shared_ptr<const Texture> Get(const fs::path& file) {
    const std::string key = file.lexically_normal().string();
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    auto t = std::make_shared<Texture>(LoadTexture(file));
    cache_[key] = t;
    return t;
  }

 private:
  std::map<std::string, std::shared_ptr<const Texture>> cache_;
};

const aiScene* ReadAssimpScene(Assimp::Importer& importer, const fs::path& file, const std::string& ext,
                               bool assimp_join) {
  // Vertices are joined by JoinIdentical below unless `assimp_join` (13 of the 27 s a
  // 2M-triangle OBJ took were assimp's JoinIdenticalVertices).
  unsigned flags = aiProcess_Triangulate | aiProcess_GenSmoothNormals |
                   (assimp_join ? aiProcess_JoinIdenticalVertices : 0u);
  if (ext == ".stl") {
    // STL facet normals are flat (often zero): regenerate, splitting at sharp edges.
    importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS);
    importer.SetPropertyFloat(AI_CONFIG_PP_GSN_MAX_SMOOTHING_ANGLE, 60.f);
    flags |= aiProcess_RemoveComponent;
  }
  if (ext == ".ply") LoadPly(file, 1.0);  // refuses what assimp would crash on
  const aiScene* scene = importer.ReadFile(file.string(), flags);
  if (!scene || !scene->mRootNode) {
    Fail(file, std::string("cannot read mesh: ") + importer.GetErrorString());
  }
  if (scene->mNumMeshes == 0) Fail(file, "file contains no meshes");
  // What assimp returned: finite positions, indices inside their mesh.
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        Fail(file, "mesh " + std::to_string(m) + " vertex " + std::to_string(v) + ": position is not finite");
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      for (unsigned k = 0; k < am->mFaces[f].mNumIndices; ++k) {
        if (am->mFaces[f].mIndices[k] >= am->mNumVertices)
          Fail(file, "mesh " + std::to_string(m) + " face " + std::to_string(f) + ": vertex index outside the mesh");
      }
    }
  }
  return scene;
}

// An embedded texture: compressed image bytes (mHeight == 0) or raw ARGB8888 texels.
std::shared_ptr<const Texture> EmbeddedTexture(const aiTexture* emb, const fs::path& file,
                                               const std::string& name) {
  if (emb->mHeight == 0) {
    cv::Mat img;
    try {
      img = DecodeImage(reinterpret_cast<const unsigned char*>(emb->pcData), emb->mWidth, cv::IMREAD_COLOR,
                        "embedded texture '" + name + "'");
    } catch (const std::runtime_error& e) {
      Fail(file, std::string("cannot decode ") + e.what());
    }
    return std::make_shared<Texture>(TextureFromMat(img));
  }
  auto t = std::make_shared<Texture>();
  t->width = static_cast<int>(emb->mWidth);
  t->height = static_cast<int>(emb->mHeight);
  t->rgb.resize(static_cast<std::size_t>(t->width) * t->height * 3);
  for (std::size_t p = 0; p < static_cast<std::size_t>(t->width) * t->height; ++p) {
    t->rgb[3 * p + 0] = emb->pcData[p].r;
    t->rgb[3 * p + 1] = emb->pcData[p].g;
    t->rgb[3 * p + 2] = emb->pcData[p].b;
  }
  return t;
}

// One assimp material: name, diffuse / base colour and its texture (embedded, or a file
// relative to the model; a PLY's "comment TextureFile" stands in for a missing map).
Material AssimpMaterial(const aiScene* scene, const aiMaterial* am, const fs::path& file,
                        const std::string& ply_texture, TextureCache* textures) {
  Material m;
  aiString name;
  if (am->Get(AI_MATKEY_NAME, name) == AI_SUCCESS) m.name = name.C_Str();
  aiColor4D c;
  if (am->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS ||
      am->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) {
    m.base_color = Eigen::Vector3f(c.r, c.g, c.b).cwiseMax(0.f).cwiseMin(1.f);
  }
  aiString tex_path;
  bool has_tex = false;
  for (aiTextureType type : {aiTextureType_DIFFUSE, aiTextureType_BASE_COLOR}) {
    if (am->GetTextureCount(type) > 0 &&
        am->GetTexture(type, 0, &tex_path) == AI_SUCCESS) {
      has_tex = true;
      break;
    }
  }
  std::string tp = has_tex ? Trim(tex_path.C_Str()) : std::string();
  if (tp.empty() && !ply_texture.empty()) tp = ply_texture;
  if (tp.empty()) return m;
  if (const aiTexture* emb = scene->GetEmbeddedTexture(tp.c_str())) {
    m.texture = EmbeddedTexture(emb, file, tp);
  } else {
    m.texture = textures->Get(TextureBeside(file, tp, m.name));
  }
  // A texture is modulated by the diffuse colour; many exporters write a grey diffuse
  // next to a map, which would darken it. Keep only explicit non-default colours.
  if (!has_tex || m.base_color.minCoeff() >= 0.59f) m.base_color.setOnes();
  return m;
}

// The vertices of `am` the faces use, joined as assimp's JoinIdenticalVertices does
// (JoinVertices in model_io_internal.h), over every attribute it compares.
JoinedVertices JoinIdentical(const aiMesh* am) {
  std::vector<VertexChannel> ch = {{&am->mVertices[0].x, 3, 3}};
  if (am->mNormals) ch.push_back({&am->mNormals[0].x, 3, 3});
  if (am->mTangents) ch.push_back({&am->mTangents[0].x, 3, 3});
  if (am->mBitangents) ch.push_back({&am->mBitangents[0].x, 3, 3});
  for (unsigned k = 0; k < AI_MAX_NUMBER_OF_TEXTURECOORDS; ++k)
    if (am->mTextureCoords[k]) ch.push_back({&am->mTextureCoords[k][0].x, 3, 3});
  for (unsigned k = 0; k < AI_MAX_NUMBER_OF_COLOR_SETS; ++k)
    if (am->mColors[k]) ch.push_back({&am->mColors[k][0].r, 4, 4});
  std::vector<char> used(am->mNumVertices, 0);
  for (unsigned f = 0; f < am->mNumFaces; ++f)
    for (unsigned k = 0; k < am->mFaces[f].mNumIndices; ++k) used[am->mFaces[f].mIndices[k]] = 1;
  return JoinVertices(ch, used);
}

// What every mesh of the file gets an array of, when any mesh has it.
struct VertexChannels {
  bool uv = false, color = false;
};

// Appends one assimp mesh under the node transform `w` (vertices, triangles and their
// material into `face_material`); returns its material index.
int AppendAssimpMesh(const aiMesh* am, const Eigen::Matrix4f& w, double scale, VertexChannels any,
                     bool assimp_join, Mesh* out, std::vector<int>* face_material) {
  const Eigen::Matrix3f lin = w.topLeftCorner<3, 3>();
  const Eigen::Matrix3f nrm = lin.inverse().transpose();
  const int base = static_cast<int>(out->positions.size());
  JoinedVertices joined;
  if (!assimp_join) joined = JoinIdentical(am);
  const std::size_t count = assimp_join ? am->mNumVertices : joined.first.size();
  for (std::size_t i = 0; i < count; ++i) {
    const unsigned v = assimp_join ? static_cast<unsigned>(i) : joined.first[i];
    const aiVector3D& p = am->mVertices[v];
    Eigen::Vector3f q = lin * Eigen::Vector3f(p.x, p.y, p.z) + w.topRightCorner<3, 1>();
    out->positions.push_back(q * static_cast<float>(scale));
    if (am->HasNormals()) {
      const aiVector3D& n = am->mNormals[v];
      Eigen::Vector3f m = nrm * Eigen::Vector3f(n.x, n.y, n.z);
      if (scale < 0) m = -m;
      out->normals.push_back(m);
    } else {
      out->normals.push_back(Eigen::Vector3f::Zero());
    }
    if (any.uv) {
      out->uvs.push_back(am->HasTextureCoords(0)
                             ? Eigen::Vector2f(am->mTextureCoords[0][v].x, am->mTextureCoords[0][v].y)
                             : Eigen::Vector2f::Zero());
    }
    if (any.color) {
      Eigen::Vector3f col = Eigen::Vector3f::Ones();
      if (am->HasVertexColors(0)) {
        col = Eigen::Vector3f(am->mColors[0][v].r, am->mColors[0][v].g, am->mColors[0][v].b)
                  .cwiseMax(0.f)
                  .cwiseMin(1.f);
      }
      out->colors.push_back(col);
    }
  }
  const int mat = std::min<int>(static_cast<int>(am->mMaterialIndex),
                                static_cast<int>(out->materials.size()) - 1);
  for (unsigned f = 0; f < am->mNumFaces; ++f) {
    const aiFace& face = am->mFaces[f];
    if (face.mNumIndices != 3) continue;  // points / lines
    auto index = [&](unsigned k) {
      const unsigned v = face.mIndices[k];
      return base + (assimp_join ? static_cast<int>(v) : joined.remap[v]);
    };
    out->triangles.emplace_back(index(0), index(1), index(2));
    face_material->push_back(mat);
  }
  return mat;
}

}  // namespace

Mesh LoadWithAssimp(const fs::path& file, double scale, bool assimp_join) {
  Assimp::Importer importer;
  const std::string ext = Lower(file.extension().string());
  const aiScene* scene = ReadAssimpScene(importer, file, ext, assimp_join);
  TextureCache textures;
  Mesh out;
  // Materials: one per assimp material.
  const std::string ply_texture = ext == ".ply" ? PlyTextureFile(file) : std::string();
  for (unsigned i = 0; i < scene->mNumMaterials; ++i) {
    out.materials.push_back(AssimpMaterial(scene, scene->mMaterials[i], file, ply_texture, &textures));
  }
  if (out.materials.empty()) out.materials.push_back(Material{});

  VertexChannels any;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) {
    any.uv |= scene->mMeshes[i]->HasTextureCoords(0);
    any.color |= scene->mMeshes[i]->HasVertexColors(0);
  }
  std::vector<int> face_material;
  bool multi_material = false;
  // Walk the node graph, applying transforms.
  struct Item {
    const aiNode* node;
    aiMatrix4x4 world;
  };
  std::vector<Item> stack{{scene->mRootNode, scene->mRootNode->mTransformation}};
  while (!stack.empty()) {
    Item it = stack.back();
    stack.pop_back();
    for (unsigned c = 0; c < it.node->mNumChildren; ++c) {
      stack.push_back({it.node->mChildren[c], it.world * it.node->mChildren[c]->mTransformation});
    }
    Eigen::Matrix4f w;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) w(r, c) = it.world[r][c];
    for (unsigned k = 0; k < it.node->mNumMeshes; ++k) {
      const aiMesh* am = scene->mMeshes[it.node->mMeshes[k]];
      if (AppendAssimpMesh(am, w, scale, any, assimp_join, &out, &face_material) != 0) multi_material = true;
    }
  }
  if (multi_material) out.face_material = std::move(face_material);
  if (out.triangles.empty()) Fail(file, "mesh has no triangles");
  // A determinant < 0 (mirroring) flips winding.
  RepairNormals(&out);
  if (any.color) {
    for (Material& m : out.materials) {
      if (!m.texture) m.base_color.setOnes();
    }
  }
  return out;
}


}  // namespace models_internal
}  // namespace testbed
