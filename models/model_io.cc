#include "models/model_io.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace testbed {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void Fail(const fs::path& file, const std::string& what) {
  throw std::runtime_error(file.string() + ": " + what);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

Texture TextureFromMat(const cv::Mat& img_in) {
  cv::Mat img = img_in;
  if (img.depth() != CV_8U) {
    cv::Mat tmp;
    img.convertTo(tmp, CV_8U, img.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
    img = tmp;
  }
  cv::Mat rgb;
  if (img.channels() == 1) {
    cv::cvtColor(img, rgb, cv::COLOR_GRAY2RGB);
  } else if (img.channels() == 4) {
    cv::cvtColor(img, rgb, cv::COLOR_BGRA2RGB);
  } else {
    cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  }
  Texture t;
  t.width = rgb.cols;
  t.height = rgb.rows;
  t.rgb.resize(static_cast<std::size_t>(t.width) * t.height * 3);
  for (int y = 0; y < rgb.rows; ++y) {
    std::memcpy(&t.rgb[static_cast<std::size_t>(y) * t.width * 3], rgb.ptr(y),
                static_cast<std::size_t>(t.width) * 3);
  }
  return t;
}

cv::Mat MatFromTexture(const Texture& t) {
  cv::Mat rgb(t.height, t.width, CV_8UC3, const_cast<std::uint8_t*>(t.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

float SrgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}
float LinearToSrgb(float c) {
  c = std::clamp(c, 0.f, 1.f);
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.f / 2.4f) - 0.055f;
}

// Replaces missing / zero / non-finite normals by area-weighted ones.
void RepairNormals(Mesh* mesh) {
  bool bad = mesh->normals.size() != mesh->positions.size();
  if (!bad) {
    for (const auto& n : mesh->normals) {
      if (!n.allFinite() || n.squaredNorm() < 1e-12f) {
        bad = true;
        break;
      }
    }
  }
  if (!bad) {
    for (auto& n : mesh->normals) n.normalize();
    return;
  }
  std::vector<Eigen::Vector3f> old = mesh->normals;
  mesh->ComputeVertexNormals();
  if (old.size() == mesh->normals.size()) {
    for (std::size_t i = 0; i < old.size(); ++i) {
      if (old[i].allFinite() && old[i].squaredNorm() >= 1e-12f) mesh->normals[i] = old[i].normalized();
    }
  }
}

// Drops materials no face uses and renumbers the rest (keeps at least one).
void CompactMaterials(Mesh* mesh) {
  const std::size_t nm = mesh->materials.size();
  if (nm <= 1) return;
  std::vector<int> remap(nm, -1);
  std::vector<Material> kept;
  for (std::size_t f = 0; f < mesh->triangles.size(); ++f) {
    const int m = mesh->MaterialOf(f);
    if (remap[m] < 0) {
      remap[m] = static_cast<int>(kept.size());
      kept.push_back(mesh->materials[m]);
    }
  }
  if (kept.empty()) kept.push_back(mesh->materials[0]);
  if (!mesh->face_material.empty()) {
    for (int& m : mesh->face_material) m = remap[m];
    if (kept.size() == 1) mesh->face_material.clear();
  }
  mesh->materials = std::move(kept);
}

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

const aiScene* ReadAssimpScene(Assimp::Importer& importer, const fs::path& file, const std::string& ext) {
  unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                   aiProcess_GenSmoothNormals;
  if (ext == ".stl") {
    // STL facet normals are flat (often zero): regenerate, splitting at sharp edges.
    importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS, aiComponent_NORMALS);
    importer.SetPropertyFloat(AI_CONFIG_PP_GSN_MAX_SMOOTHING_ANGLE, 60.f);
    flags |= aiProcess_RemoveComponent;
  }
  const aiScene* scene = importer.ReadFile(file.string(), flags);
  if (!scene || !scene->mRootNode) {
    Fail(file, std::string("cannot read mesh: ") + importer.GetErrorString());
  }
  if (scene->mNumMeshes == 0) Fail(file, "file contains no meshes");
  return scene;
}

// An embedded texture: compressed image bytes (mHeight == 0) or raw ARGB8888 texels.
std::shared_ptr<const Texture> EmbeddedTexture(const aiTexture* emb, const fs::path& file,
                                               const std::string& name) {
  if (emb->mHeight == 0) {
    cv::Mat buf(1, static_cast<int>(emb->mWidth), CV_8U, reinterpret_cast<void*>(emb->pcData));
    cv::Mat img = cv::imdecode(buf, cv::IMREAD_COLOR);
    if (img.empty()) Fail(file, "cannot decode embedded texture '" + name + "'");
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
  const fs::path dir = file.parent_path();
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
    std::string rel = tp;
    std::replace(rel.begin(), rel.end(), '\\', '/');
    fs::path tf = fs::path(rel).is_absolute() ? fs::path(rel) : dir / rel;
    if (!fs::exists(tf)) tf = dir / fs::path(rel).filename();
    if (!fs::exists(tf)) {
      Fail(file, "material '" + m.name + "' names texture '" + tp +
                     "' which does not exist (looked for " + (dir / rel).string() + ")");
    }
    m.texture = textures->Get(tf);
  }
  // A texture is modulated by the diffuse colour; many exporters write a grey diffuse
  // next to a map, which would darken it. Keep only explicit non-default colours.
  if (!has_tex || m.base_color.minCoeff() >= 0.59f) m.base_color.setOnes();
  return m;
}

// What every mesh of the file gets an array of, when any mesh has it.
struct VertexChannels {
  bool uv = false, color = false;
};

// Appends one assimp mesh under the node transform `w` (vertices, triangles and their
// material into `face_material`); returns its material index.
int AppendAssimpMesh(const aiMesh* am, const Eigen::Matrix4f& w, double scale, VertexChannels any,
                     Mesh* out, std::vector<int>* face_material) {
  const Eigen::Matrix3f lin = w.topLeftCorner<3, 3>();
  const Eigen::Matrix3f nrm = lin.inverse().transpose();
  const int base = static_cast<int>(out->positions.size());
  for (unsigned v = 0; v < am->mNumVertices; ++v) {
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
    out->triangles.emplace_back(base + static_cast<int>(face.mIndices[0]),
                                base + static_cast<int>(face.mIndices[1]),
                                base + static_cast<int>(face.mIndices[2]));
    face_material->push_back(mat);
  }
  return mat;
}

Mesh LoadWithAssimp(const fs::path& file, double scale) {
  Assimp::Importer importer;
  const std::string ext = Lower(file.extension().string());
  const aiScene* scene = ReadAssimpScene(importer, file, ext);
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
      if (AppendAssimpMesh(am, w, scale, any, &out, &face_material) != 0) multi_material = true;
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

// ---------------------------------------------------------------------------------------
// tinygltf
// Our own file-system callbacks: libdraco (pulled in by assimp) exports its own copy of
// tinygltf's default callbacks, and the dynamic linker may bind &tinygltf::ReadWholeFile to
// that copy, which fails with "one or more FS callback not set".
bool GltfFileExists(const std::string& abs_filename, void*) {
  std::error_code ec;
  return fs::is_regular_file(abs_filename, ec);
}
std::string GltfExpandFilePath(const std::string& path, void*) { return path; }
bool GltfReadWholeFile(std::vector<unsigned char>* out, std::string* err,
                       const std::string& path, void*) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err += "cannot open " + path + "\n";
    return false;
  }
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  out->resize(static_cast<std::size_t>(std::max<std::streamoff>(size, 0)));
  if (size > 0) in.read(reinterpret_cast<char*>(out->data()), size);
  if (!in) {
    if (err) *err += "cannot read " + path + "\n";
    return false;
  }
  return true;
}
bool GltfWriteWholeFile(std::string* err, const std::string& path,
                        const std::vector<unsigned char>& contents, void*) {
  std::ofstream out(path, std::ios::binary);
  if (out) out.write(reinterpret_cast<const char*>(contents.data()), static_cast<std::streamsize>(contents.size()));
  if (!out) {
    if (err) *err += "cannot write " + path + "\n";
    return false;
  }
  return true;
}
void SetGltfCallbacks(tinygltf::TinyGLTF* t) {
  tinygltf::FsCallbacks cb;
  cb.FileExists = &GltfFileExists;
  cb.ExpandFilePath = &GltfExpandFilePath;
  cb.ReadWholeFile = &GltfReadWholeFile;
  cb.WriteWholeFile = &GltfWriteWholeFile;
  cb.user_data = nullptr;
  t->SetFsCallbacks(cb);
}

bool KeepEncodedImage(tinygltf::Image* image, const int /*image_idx*/, std::string* /*err*/,
                      std::string* /*warn*/, int /*req_w*/, int /*req_h*/,
                      const unsigned char* bytes, int size, void* /*user*/) {
  // Decoding is deferred: only the base-colour image is decoded (with OpenCV).
  image->image.assign(bytes, bytes + size);
  image->width = 0;
  image->height = 0;
  image->component = 0;
  image->as_is = true;
  return true;
}

template <typename T>
void ReadAccessor(const tinygltf::Model& model, int accessor_index, int want_components,
                  const fs::path& file, const std::string& what, std::vector<T>* out_flat) {
  if (accessor_index < 0 || accessor_index >= static_cast<int>(model.accessors.size())) {
    Fail(file, what + ": accessor index " + std::to_string(accessor_index) + " out of range");
  }
  const tinygltf::Accessor& acc = model.accessors[accessor_index];
  const int comps = tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(acc.type));
  if (comps != want_components) {
    Fail(file, what + ": expected " + std::to_string(want_components) + " components, got " +
                   std::to_string(comps));
  }
  if (acc.sparse.isSparse) Fail(file, what + ": sparse accessors are not supported");
  out_flat->assign(acc.count * comps, T(0));
  if (acc.bufferView < 0) return;  // all zeros per spec
  const tinygltf::BufferView& bv = model.bufferViews.at(acc.bufferView);
  const tinygltf::Buffer& buf = model.buffers.at(bv.buffer);
  const int csize = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(acc.componentType));
  if (csize <= 0) Fail(file, what + ": bad component type");
  const std::size_t stride = acc.ByteStride(bv) > 0 ? acc.ByteStride(bv) : csize * comps;
  const std::size_t start = bv.byteOffset + acc.byteOffset;
  if (acc.count > 0 && start + stride * (acc.count - 1) + csize * comps > buf.data.size()) {
    Fail(file, what + ": accessor reads past the end of buffer " + std::to_string(bv.buffer));
  }
  for (std::size_t i = 0; i < acc.count; ++i) {
    const unsigned char* p = buf.data.data() + start + stride * i;
    for (int c = 0; c < comps; ++c) {
      const unsigned char* q = p + c * csize;
      double v = 0;
      switch (acc.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: { float f; std::memcpy(&f, q, 4); v = f; break; }
        case TINYGLTF_COMPONENT_TYPE_DOUBLE: { double d; std::memcpy(&d, q, 8); v = d; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: v = *q; if (acc.normalized) v /= 255.0; break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: v = static_cast<std::int8_t>(*q); if (acc.normalized) v = std::max(v / 127.0, -1.0); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { std::uint16_t s; std::memcpy(&s, q, 2); v = s; if (acc.normalized) v /= 65535.0; break; }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { std::int16_t s; std::memcpy(&s, q, 2); v = s; if (acc.normalized) v = std::max(v / 32767.0, -1.0); break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { std::uint32_t s; std::memcpy(&s, q, 4); v = s; break; }
        case TINYGLTF_COMPONENT_TYPE_INT: { std::int32_t s; std::memcpy(&s, q, 4); v = s; break; }
        default: Fail(file, what + ": unsupported component type " + std::to_string(acc.componentType));
      }
      (*out_flat)[i * comps + c] = static_cast<T>(v);
    }
  }
}

Eigen::Matrix4d NodeMatrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[c * 4 + r];  // column-major
    return m;
  }
  Eigen::Affine3d a = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) a.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4) {
    a.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized());
  }
  if (n.scale.size() == 3) a.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return a.matrix();
}

// The attributes of one glTF primitive, as flat arrays (COLOR_0 cut to RGB).
struct PrimitiveData {
  std::vector<double> pos, nor, uv, col;
  std::vector<std::uint32_t> idx;
  std::size_t n = 0;  // vertices
};

// Reads a parsed glTF model into one Mesh: materials and images on first use, meshes
// under their node transforms.
class GltfReader {
 public:
  GltfReader(const tinygltf::Model& model, const fs::path& file, double scale)
      : model_(model), file_(file), scale_(scale) {
    for (const auto& gm : model.meshes)
      for (const auto& prim : gm.primitives) {
        any_uv_ |= prim.attributes.count("TEXCOORD_0") > 0;
        any_color_ |= prim.attributes.count("COLOR_0") > 0;
      }
  }
  // Walks the default scene's node graph (or every root node, or every mesh).
  void AddScene();
  Mesh Finish();

 private:
  std::shared_ptr<const Texture> ImageTexture(int image_index);
  int MaterialOf(int gm);  // gltf material (-1 = default) -> out material
  PrimitiveData ReadPrimitive(const tinygltf::Primitive& prim, const std::string& what) const;
  void AddMesh(int mesh_index, const Eigen::Matrix4d& world);
  std::vector<int> Roots();

  const tinygltf::Model& model_;
  const fs::path file_;
  const double scale_;
  bool any_uv_ = false, any_color_ = false;
  Mesh out_;
  std::vector<int> face_material_;
  std::map<int, int> material_slot_;
  std::map<int, std::shared_ptr<const Texture>> image_cache_;
};

std::shared_ptr<const Texture> GltfReader::ImageTexture(int image_index) {
  auto it = image_cache_.find(image_index);
  if (it != image_cache_.end()) return it->second;
  const tinygltf::Image& im = model_.images.at(image_index);
  std::shared_ptr<const Texture> t;
  if (!im.image.empty() && im.width == 0) {
    cv::Mat buf(1, static_cast<int>(im.image.size()), CV_8U, const_cast<unsigned char*>(im.image.data()));
    cv::Mat img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
    if (img.empty()) Fail(file_, "cannot decode image " + std::to_string(image_index) + " '" + im.uri + "'");
    t = std::make_shared<Texture>(TextureFromMat(img));
  } else if (!im.image.empty() && im.width > 0) {  // already decoded pixels
    auto tex = std::make_shared<Texture>();
    tex->width = im.width;
    tex->height = im.height;
    tex->rgb.resize(static_cast<std::size_t>(im.width) * im.height * 3);
    const int comp = std::max(1, im.component);
    for (std::size_t p = 0; p < static_cast<std::size_t>(im.width) * im.height; ++p)
      for (int c = 0; c < 3; ++c) tex->rgb[3 * p + c] = im.image[p * comp + std::min(c, comp - 1)];
    t = tex;
  } else if (!im.uri.empty()) {
    t = std::make_shared<Texture>(LoadTexture(file_.parent_path() / im.uri));
  } else {
    Fail(file_, "image " + std::to_string(image_index) + " has no data");
  }
  image_cache_[image_index] = t;
  return t;
}

int GltfReader::MaterialOf(int gm) {
  auto it = material_slot_.find(gm);
  if (it != material_slot_.end()) return it->second;
  Material m;
  if (gm >= 0) {
    const tinygltf::Material& mat = model_.materials.at(gm);
    m.name = mat.name;
    const auto& f = mat.pbrMetallicRoughness.baseColorFactor;
    if (f.size() >= 3) {
      m.base_color = Eigen::Vector3f(LinearToSrgb(static_cast<float>(f[0])),
                                     LinearToSrgb(static_cast<float>(f[1])),
                                     LinearToSrgb(static_cast<float>(f[2])));
    }
    const int ti = mat.pbrMetallicRoughness.baseColorTexture.index;
    if (ti >= 0) {
      const tinygltf::Texture& tex = model_.textures.at(ti);
      if (tex.source >= 0) m.texture = ImageTexture(tex.source);
    }
  } else {
    m.base_color.setOnes();
  }
  const int slot = static_cast<int>(out_.materials.size());
  out_.materials.push_back(std::move(m));
  material_slot_[gm] = slot;
  return slot;
}

PrimitiveData GltfReader::ReadPrimitive(const tinygltf::Primitive& prim, const std::string& what) const {
  PrimitiveData d;
  auto pit = prim.attributes.find("POSITION");
  if (pit == prim.attributes.end()) Fail(file_, what + ": no POSITION attribute");
  ReadAccessor(model_, pit->second, 3, file_, what + " POSITION", &d.pos);
  d.n = d.pos.size() / 3;
  if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end())
    ReadAccessor(model_, it->second, 3, file_, what + " NORMAL", &d.nor);
  if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end())
    ReadAccessor(model_, it->second, 2, file_, what + " TEXCOORD_0", &d.uv);
  if (auto it = prim.attributes.find("COLOR_0"); it != prim.attributes.end()) {
    const int comps = tinygltf::GetNumComponentsInType(
        static_cast<std::uint32_t>(model_.accessors.at(it->second).type));
    ReadAccessor(model_, it->second, comps, file_, what + " COLOR_0", &d.col);
    if (comps == 4) {
      std::vector<double> c3;
      for (std::size_t i = 0; i < d.col.size() / 4; ++i)
        for (int c = 0; c < 3; ++c) c3.push_back(d.col[i * 4 + c]);
      d.col = c3;
    }
  }
  return d;
}

void GltfReader::AddMesh(int mesh_index, const Eigen::Matrix4d& world) {
  const tinygltf::Mesh& gm = model_.meshes.at(mesh_index);
  const Eigen::Matrix3d lin = world.topLeftCorner<3, 3>();
  const Eigen::Matrix3d nrm = lin.inverse().transpose();
  const bool flip = lin.determinant() < 0;
  for (std::size_t pi = 0; pi < gm.primitives.size(); ++pi) {
    const tinygltf::Primitive& prim = gm.primitives[pi];
    const std::string what = "mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(pi);
    if (prim.mode != -1 && prim.mode != TINYGLTF_MODE_TRIANGLES) continue;
    PrimitiveData d = ReadPrimitive(prim, what);
    const std::size_t n = d.n;
    const int base = static_cast<int>(out_.positions.size());
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p = lin * Eigen::Vector3d(d.pos[3 * i], d.pos[3 * i + 1], d.pos[3 * i + 2]) +
                                world.topRightCorner<3, 1>();
      out_.positions.push_back((p * scale_).cast<float>());
      if (d.nor.size() == 3 * n) {
        out_.normals.push_back((nrm * Eigen::Vector3d(d.nor[3 * i], d.nor[3 * i + 1], d.nor[3 * i + 2])).cast<float>());
      } else {
        out_.normals.push_back(Eigen::Vector3f::Zero());
      }
      if (any_uv_) {
        out_.uvs.push_back(d.uv.size() == 2 * n
                               ? Eigen::Vector2f(static_cast<float>(d.uv[2 * i]),
                                                 static_cast<float>(1.0 - d.uv[2 * i + 1]))
                               : Eigen::Vector2f::Zero());
      }
      if (any_color_) {
        out_.colors.push_back(d.col.size() == 3 * n
                                  ? Eigen::Vector3f(LinearToSrgb(static_cast<float>(d.col[3 * i])),
                                                    LinearToSrgb(static_cast<float>(d.col[3 * i + 1])),
                                                    LinearToSrgb(static_cast<float>(d.col[3 * i + 2])))
                                  : Eigen::Vector3f::Ones());
      }
    }
    std::vector<std::uint32_t>& idx = d.idx;
    if (prim.indices >= 0) {
      ReadAccessor(model_, prim.indices, 1, file_, what + " indices", &idx);
    } else {
      idx.resize(n);
      for (std::size_t i = 0; i < n; ++i) idx[i] = static_cast<std::uint32_t>(i);
    }
    if (idx.size() % 3 != 0) Fail(file_, what + ": index count " + std::to_string(idx.size()) + " is not a multiple of 3");
    const int mat = MaterialOf(prim.material);
    for (std::size_t t = 0; t < idx.size(); t += 3) {
      for (int k = 0; k < 3; ++k) {
        if (idx[t + k] >= n) Fail(file_, what + ": index " + std::to_string(idx[t + k]) + " out of range");
      }
      Eigen::Vector3i tri(base + static_cast<int>(idx[t]), base + static_cast<int>(idx[t + 1]),
                          base + static_cast<int>(idx[t + 2]));
      if (flip) std::swap(tri[1], tri[2]);
      out_.triangles.push_back(tri);
      face_material_.push_back(mat);
    }
  }
}

std::vector<int> GltfReader::Roots() {
  std::vector<int> roots;
  if (!model_.scenes.empty()) {
    const int s = model_.defaultScene >= 0 && model_.defaultScene < static_cast<int>(model_.scenes.size())
                      ? model_.defaultScene : 0;
    return model_.scenes[s].nodes;
  }
  std::vector<bool> is_child(model_.nodes.size(), false);
  for (const auto& n : model_.nodes)
    for (int c : n.children) if (c >= 0 && c < static_cast<int>(is_child.size())) is_child[c] = true;
  for (std::size_t i = 0; i < model_.nodes.size(); ++i) if (!is_child[i]) roots.push_back(static_cast<int>(i));
  if (model_.nodes.empty())
    for (std::size_t i = 0; i < model_.meshes.size(); ++i) AddMesh(static_cast<int>(i), Eigen::Matrix4d::Identity());
  return roots;
}

void GltfReader::AddScene() {
  std::vector<std::pair<int, Eigen::Matrix4d>> stack;
  for (int r : Roots()) stack.emplace_back(r, Eigen::Matrix4d::Identity());
  int guard = 0;
  while (!stack.empty()) {
    auto [ni, parent] = stack.back();
    stack.pop_back();
    if (ni < 0 || ni >= static_cast<int>(model_.nodes.size())) Fail(file_, "node index " + std::to_string(ni) + " out of range");
    if (++guard > 1000000) Fail(file_, "node graph has a cycle");
    const tinygltf::Node& node = model_.nodes[ni];
    const Eigen::Matrix4d world = parent * NodeMatrix(node);
    if (node.mesh >= 0) AddMesh(node.mesh, world);
    for (int c : node.children) stack.emplace_back(c, world);
  }
}

Mesh GltfReader::Finish() {
  if (out_.triangles.empty()) Fail(file_, "glTF contains no triangles");
  if (out_.materials.empty()) out_.materials.push_back(Material{});
  bool multi = false;
  for (int m : face_material_) multi |= (m != 0);
  if (multi) out_.face_material = std::move(face_material_);
  RepairNormals(&out_);
  return std::move(out_);
}

Mesh LoadWithTinyGltf(const fs::path& file, double scale) {
  tinygltf::TinyGLTF loader;
  SetGltfCallbacks(&loader);
  loader.SetImageLoader(&KeepEncodedImage, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const bool binary = Lower(file.extension().string()) == ".glb";
  const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, file.string())
                         : loader.LoadASCIIFromFile(&model, &err, &warn, file.string());
  if (!ok) Fail(file, "cannot read glTF: " + Trim(err.empty() ? warn : err));
  GltfReader reader(model, file, scale);
  reader.AddScene();
  return reader.Finish();
}

// ---------------------------------------------------------------------------------------
// writers
void EnsureParent(const fs::path& file) {
  if (file.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    if (ec) Fail(file, "cannot create folder " + file.parent_path().string() + ": " + ec.message());
  }
}

void CheckMesh(const Mesh& mesh, const fs::path& file) {
  std::string err;
  if (!mesh.IsValid(&err)) Fail(file, "cannot write an invalid mesh: " + err);
}

std::string SafeName(const std::string& s, const std::string& fallback) {
  std::string r;
  for (char c : s) r += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return r.empty() ? fallback : r;
}

}  // namespace

Texture LoadTexture(const fs::path& file) {
  if (!fs::is_regular_file(file)) Fail(file, "texture file does not exist");
  cv::Mat img = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (img.empty()) Fail(file, "cannot decode texture image");
  return TextureFromMat(img);
}

void SaveTexture(const Texture& texture, const fs::path& file) {
  if (texture.empty() || texture.rgb.size() != static_cast<std::size_t>(texture.width) * texture.height * 3) {
    Fail(file, "cannot write an empty or inconsistent texture");
  }
  EnsureParent(file);
  if (!cv::imwrite(file.string(), MatFromTexture(texture))) Fail(file, "cannot write image");
}

Mesh LoadMesh(const fs::path& file, double scale) {
  if (!fs::is_regular_file(file)) Fail(file, "mesh file does not exist");
  if (!(scale != 0) || !std::isfinite(scale)) Fail(file, "scale must be finite and non-zero");
  const std::string ext = Lower(file.extension().string());
  Mesh m = (ext == ".gltf" || ext == ".glb") ? LoadWithTinyGltf(file, scale)
                                              : LoadWithAssimp(file, scale);
  CompactMaterials(&m);
  std::string err;
  if (!m.IsValid(&err)) Fail(file, "loaded mesh is invalid: " + err);
  return m;
}

void SaveObj(const Mesh& mesh, const fs::path& file) {
  CheckMesh(mesh, file);
  EnsureParent(file);
  const std::string stem = file.stem().string();
  const fs::path mtl = file.parent_path() / (stem + ".mtl");
  std::ofstream out(file);
  if (!out) Fail(file, "cannot open for writing");
  std::ofstream mo(mtl);
  if (!mo) Fail(mtl, "cannot open for writing");
  out.precision(9);
  mo.precision(6);
  out << "# written by testbed models\nmtllib " << mtl.filename().string() << "\n";
  const bool colors = !mesh.colors.empty();
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const auto& p = mesh.positions[i];
    out << "v " << p.x() << ' ' << p.y() << ' ' << p.z();
    if (colors) out << ' ' << mesh.colors[i].x() << ' ' << mesh.colors[i].y() << ' ' << mesh.colors[i].z();
    out << '\n';
  }
  for (const auto& t : mesh.uvs) out << "vt " << t.x() << ' ' << t.y() << '\n';
  for (const auto& n : mesh.normals) out << "vn " << n.x() << ' ' << n.y() << ' ' << n.z() << '\n';
  std::map<const Texture*, std::string> written;
  std::vector<std::string> names;
  for (std::size_t k = 0; k < mesh.materials.size(); ++k) {
    const Material& m = mesh.materials[k];
    const std::string name = "mat" + std::to_string(k) + "_" + SafeName(m.name, "default");
    names.push_back(name);
    mo << "newmtl " << name << "\nKa 0 0 0\nKd " << m.base_color.x() << ' ' << m.base_color.y()
       << ' ' << m.base_color.z() << "\nKs 0 0 0\nd 1\nillum 1\n";
    if (m.texture && !m.texture->empty()) {
      auto it = written.find(m.texture.get());
      if (it == written.end()) {
        const std::string png = stem + "_tex" + std::to_string(written.size()) + ".png";
        SaveTexture(*m.texture, file.parent_path() / png);
        it = written.emplace(m.texture.get(), png).first;
      }
      mo << "map_Kd " << it->second << '\n';
    }
    mo << '\n';
  }
  const bool uv = !mesh.uvs.empty();
  int current = -1;
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const int m = mesh.MaterialOf(f);
    if (m != current) {
      out << "usemtl " << names[m] << '\n';
      current = m;
    }
    out << 'f';
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.triangles[f][k] + 1;
      if (uv) out << ' ' << i << '/' << i << '/' << i;
      else out << ' ' << i << "//" << i;
    }
    out << '\n';
  }
  if (!out) Fail(file, "write failed");
}

namespace {

// Builds a tinygltf model of one mesh: a single buffer of aligned views, accessors,
// embedded PNG images, one material per mesh material and one primitive per material
// in use.
class GltfWriter {
 public:
  GltfWriter(const Mesh& mesh, const fs::path& file) : mesh_(mesh), file_(file) {
    model_.asset.version = "2.0";
    model_.asset.generator = "testbed models";
  }
  void AddVertexAttributes();
  void AddMaterials();
  void AddPrimitivesAndScene();
  void Write(bool binary);

 private:
  int AddView(const void* bytes, std::size_t size, int target);
  int AddAccessor(int view, int comp_type, int type, std::size_t count, std::vector<double> mn,
                  std::vector<double> mx);
  // A float attribute of `components` per vertex (no min / max).
  int AddFloatAttribute(const std::vector<float>& values, int type);
  int TextureIndex(const Texture* texture);

  const Mesh& mesh_;
  const fs::path& file_;
  tinygltf::Model model_;
  tinygltf::Buffer buffer_;
  std::map<std::string, int> attributes_;
  std::map<const Texture*, int> texture_index_;
};

int GltfWriter::AddView(const void* bytes, std::size_t size, int target) {
  auto& data = buffer_.data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView bv;
  bv.buffer = 0;
  bv.byteOffset = data.size();
  bv.byteLength = size;
  bv.target = target;
  const auto* b = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), b, b + size);
  model_.bufferViews.push_back(bv);
  return static_cast<int>(model_.bufferViews.size()) - 1;
}

int GltfWriter::AddAccessor(int view, int comp_type, int type, std::size_t count,
                            std::vector<double> mn, std::vector<double> mx) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.byteOffset = 0;
  a.componentType = comp_type;
  a.type = type;
  a.count = count;
  a.minValues = std::move(mn);
  a.maxValues = std::move(mx);
  model_.accessors.push_back(a);
  return static_cast<int>(model_.accessors.size()) - 1;
}

int GltfWriter::AddFloatAttribute(const std::vector<float>& values, int type) {
  const std::size_t n = mesh_.positions.size();
  return AddAccessor(AddView(values.data(), values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_FLOAT, type, n, {}, {});
}

void GltfWriter::AddVertexAttributes() {
  const Mesh& mesh = mesh_;
  const std::size_t n = mesh.positions.size();
  std::vector<float> pos(3 * n), nor(3 * n);
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      pos[3 * i + c] = mesh.positions[i][c];
      nor[3 * i + c] = mesh.normals[i][c];
    }
    lo = lo.cwiseMin(mesh.positions[i]);
    hi = hi.cwiseMax(mesh.positions[i]);
  }
  attributes_["POSITION"] = AddAccessor(AddView(pos.data(), pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                        TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n,
                                        {lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()});
  attributes_["NORMAL"] = AddFloatAttribute(nor, TINYGLTF_TYPE_VEC3);
  if (!mesh.uvs.empty()) {
    std::vector<float> uv(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
      uv[2 * i] = mesh.uvs[i].x();
      uv[2 * i + 1] = 1.f - mesh.uvs[i].y();  // glTF: v down
    }
    attributes_["TEXCOORD_0"] = AddFloatAttribute(uv, TINYGLTF_TYPE_VEC2);
  }
  if (!mesh.colors.empty()) {
    std::vector<float> col(3 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) col[3 * i + c] = SrgbToLinear(mesh.colors[i][c]);
    attributes_["COLOR_0"] = AddFloatAttribute(col, TINYGLTF_TYPE_VEC3);
  }
}

int GltfWriter::TextureIndex(const Texture* texture) {
  auto it = texture_index_.find(texture);
  if (it != texture_index_.end()) return it->second;
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", MatFromTexture(*texture), png)) Fail(file_, "cannot encode texture as PNG");
  tinygltf::Image im;
  im.name = "texture" + std::to_string(model_.images.size());
  im.mimeType = "image/png";
  im.bufferView = AddView(png.data(), png.size(), 0);
  model_.images.push_back(im);
  tinygltf::Texture tex;
  tex.source = static_cast<int>(model_.images.size()) - 1;
  model_.textures.push_back(tex);
  return texture_index_.emplace(texture, static_cast<int>(model_.textures.size()) - 1).first->second;
}

void GltfWriter::AddMaterials() {
  for (std::size_t k = 0; k < mesh_.materials.size(); ++k) {
    const Material& m = mesh_.materials[k];
    tinygltf::Material gm;
    gm.name = m.name;
    gm.pbrMetallicRoughness.baseColorFactor = {SrgbToLinear(m.base_color.x()), SrgbToLinear(m.base_color.y()),
                                               SrgbToLinear(m.base_color.z()), 1.0};
    gm.pbrMetallicRoughness.metallicFactor = 0.0;
    gm.pbrMetallicRoughness.roughnessFactor = 0.8;
    if (m.texture && !m.texture->empty()) {
      gm.pbrMetallicRoughness.baseColorTexture.index = TextureIndex(m.texture.get());
    }
    model_.materials.push_back(gm);
  }
}

void GltfWriter::AddPrimitivesAndScene() {
  tinygltf::Mesh gmesh;
  for (std::size_t k = 0; k < mesh_.materials.size(); ++k) {
    std::vector<std::uint32_t> idx;
    for (std::size_t f = 0; f < mesh_.triangles.size(); ++f) {
      if (mesh_.MaterialOf(f) != static_cast<int>(k)) continue;
      for (int c = 0; c < 3; ++c) idx.push_back(static_cast<std::uint32_t>(mesh_.triangles[f][c]));
    }
    if (idx.empty()) continue;
    tinygltf::Primitive prim;
    prim.attributes = attributes_;
    prim.material = static_cast<int>(k);
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.indices = AddAccessor(AddView(idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                               TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size(), {}, {});
    gmesh.primitives.push_back(prim);
  }
  while (buffer_.data.size() % 4) buffer_.data.push_back(0);
  model_.buffers.push_back(buffer_);
  model_.meshes.push_back(gmesh);
  tinygltf::Node node;
  node.mesh = 0;
  model_.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes = {0};
  model_.scenes.push_back(scene);
  model_.defaultScene = 0;
}

void GltfWriter::Write(bool binary) {
  EnsureParent(file_);
  tinygltf::TinyGLTF writer;
  SetGltfCallbacks(&writer);
  if (!writer.WriteGltfSceneToFile(&model_, file_.string(), /*embedImages=*/true,
                                   /*embedBuffers=*/true, /*prettyPrint=*/!binary, binary)) {
    Fail(file_, "tinygltf could not write the file");
  }
}

}  // namespace

void SaveGltf(const Mesh& mesh, const fs::path& file) {
  CheckMesh(mesh, file);
  const std::string ext = Lower(file.extension().string());
  if (ext != ".gltf" && ext != ".glb") Fail(file, "SaveGltf: extension must be .gltf or .glb");
  GltfWriter writer(mesh, file);
  writer.AddVertexAttributes();
  writer.AddMaterials();
  writer.AddPrimitivesAndScene();
  writer.Write(ext == ".glb");
}

void SavePly(const Mesh& mesh, const fs::path& file, double file_units_per_metre, bool binary) {
  CheckMesh(mesh, file);
  if (!(file_units_per_metre > 0) || !std::isfinite(file_units_per_metre)) {
    Fail(file, "file_units_per_metre must be positive, got " + std::to_string(file_units_per_metre));
  }
  EnsureParent(file);
  // Texture: the first textured material (PLY carries one texture).
  std::shared_ptr<const Texture> texture;
  for (const Material& m : mesh.materials) {
    if (m.texture && !m.texture->empty()) {
      if (texture && texture != m.texture && texture->rgb != m.texture->rgb) {
        Fail(file, "PLY holds one texture; the mesh has several distinct textures (bake them "
                   "into one atlas first)");
      }
      texture = m.texture;
    }
  }
  const bool with_uv = texture && !mesh.uvs.empty();
  const std::size_t n = mesh.positions.size();
  // Colours: per-vertex if present; otherwise bake material colours for untextured meshes.
  std::vector<Eigen::Vector3f> colors = mesh.colors;
  if (colors.empty() && !with_uv) {
    colors.assign(n, mesh.materials[0].base_color);
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f)
      for (int k = 0; k < 3; ++k) colors[mesh.triangles[f][k]] = mesh.materials[mesh.MaterialOf(f)].base_color;
  }
  const bool with_color = !colors.empty();
  std::string tex_name;
  if (with_uv) {
    tex_name = file.stem().string() + ".png";
    SaveTexture(*texture, file.parent_path() / tex_name);
  }
  std::ofstream out(file, std::ios::binary);
  if (!out) Fail(file, "cannot open for writing");
  out << "ply\nformat " << (binary ? "binary_little_endian" : "ascii") << " 1.0\n";
  out << "comment written by testbed models, units: " << file_units_per_metre << " per metre\n";
  if (with_uv) out << "comment TextureFile " << tex_name << "\n";
  out << "element vertex " << n << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\n";
  if (with_color) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (with_uv) out << "property float texture_u\nproperty float texture_v\n";
  out << "element face " << mesh.triangles.size() << "\n"
      << "property list uchar int vertex_indices\nend_header\n";
  auto to_u8 = [](float c) {
    return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.f, 1.f) * 255.f));
  };
  const float s = static_cast<float>(file_units_per_metre);
  if (binary) {
    static_assert(sizeof(float) == 4, "float must be 4 bytes");
    std::vector<char> rec;
    for (std::size_t i = 0; i < n; ++i) {
      rec.clear();
      auto put = [&](const void* p, std::size_t size) {
        const char* c = static_cast<const char*>(p);
        rec.insert(rec.end(), c, c + size);
      };
      const Eigen::Vector3f p = mesh.positions[i] * s;
      put(p.data(), 12);
      put(mesh.normals[i].data(), 12);
      if (with_color) {
        const std::uint8_t c[3] = {to_u8(colors[i].x()), to_u8(colors[i].y()), to_u8(colors[i].z())};
        put(c, 3);
      }
      if (with_uv) put(mesh.uvs[i].data(), 8);
      out.write(rec.data(), static_cast<std::streamsize>(rec.size()));
    }
    for (const auto& t : mesh.triangles) {
      const std::uint8_t three = 3;
      out.write(reinterpret_cast<const char*>(&three), 1);
      const std::int32_t idx[3] = {t[0], t[1], t[2]};
      out.write(reinterpret_cast<const char*>(idx), 12);
    }
  } else {
    out.precision(9);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f p = mesh.positions[i] * s;
      const Eigen::Vector3f& nn = mesh.normals[i];
      out << p.x() << ' ' << p.y() << ' ' << p.z() << ' ' << nn.x() << ' ' << nn.y() << ' ' << nn.z();
      if (with_color) {
        out << ' ' << int(to_u8(colors[i].x())) << ' ' << int(to_u8(colors[i].y())) << ' '
            << int(to_u8(colors[i].z()));
      }
      if (with_uv) out << ' ' << mesh.uvs[i].x() << ' ' << mesh.uvs[i].y();
      out << '\n';
    }
    for (const auto& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  }
  if (!out) Fail(file, "write failed");
}

}  // namespace testbed
