// glTF / GLB (tinygltf): the reader behind LoadMesh and SaveGltf.
#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "core/limits.h"
#include "models/gltf_io.h"
#include "models/image_decode.h"
#include "models/model_io.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace fs = std::filesystem;
namespace models_internal {
namespace {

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
  // Sizes from the file's own declarations, checked before any allocation: a count of
  // 4294967296 over a 144-byte view once allocated 16 GB (the fuzzer's glTF input 4225).
  if (acc.count == 0 || acc.count > limits::kMaxMeshElements)
    Fail(file, what + ": accessor count " + std::to_string(acc.count) + " outside 1.." +
                   std::to_string(limits::kMaxMeshElements));
  if (acc.bufferView < 0 || acc.bufferView >= static_cast<int>(model.bufferViews.size()))
    Fail(file, what + ": accessor has no valid bufferView (zero-filled accessors are not supported)");
  const tinygltf::BufferView& bv = model.bufferViews[static_cast<std::size_t>(acc.bufferView)];
  if (bv.buffer < 0 || bv.buffer >= static_cast<int>(model.buffers.size()))
    Fail(file, what + ": bufferView names buffer " + std::to_string(bv.buffer) + ", which does not exist");
  const tinygltf::Buffer& buf = model.buffers[static_cast<std::size_t>(bv.buffer)];
  if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset)
    Fail(file, what + ": bufferView " + std::to_string(acc.bufferView) + " (offset " + std::to_string(bv.byteOffset) +
                   ", length " + std::to_string(bv.byteLength) + ") lies outside buffer " + std::to_string(bv.buffer) +
                   " of " + std::to_string(buf.data.size()) + " bytes");
  const int csize = tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(acc.componentType));
  if (csize <= 0) Fail(file, what + ": bad component type");
  const int declared_stride = acc.ByteStride(bv);
  if (declared_stride < 0 || declared_stride > 252) Fail(file, what + ": bad byteStride");
  const std::size_t elem = static_cast<std::size_t>(csize) * comps;
  const std::size_t stride = declared_stride > 0 ? static_cast<std::size_t>(declared_stride) : elem;
  if (acc.byteOffset > bv.byteLength || stride * (acc.count - 1) + elem > bv.byteLength - acc.byteOffset)
    Fail(file, what + ": accessor of " + std::to_string(acc.count) + " elements reads past the end of bufferView " +
                   std::to_string(acc.bufferView) + " (" + std::to_string(bv.byteLength) + " bytes)");
  const std::size_t start = bv.byteOffset + acc.byteOffset;
  out_flat->assign(acc.count * comps, T(0));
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
    cv::Mat img;
    try {
      img = DecodeImage(im.image.data(), im.image.size(), cv::IMREAD_UNCHANGED,
                        "image " + std::to_string(image_index) + " '" + im.uri + "'");
    } catch (const std::runtime_error& e) {
      Fail(file_, std::string("cannot decode ") + e.what());
    }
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
    // tinygltf fills the glTF defaults (metallic 1, roughness 1) when absent.
    m.metallic = static_cast<float>(std::clamp(mat.pbrMetallicRoughness.metallicFactor, 0.0, 1.0));
    m.roughness = static_cast<float>(std::clamp(mat.pbrMetallicRoughness.roughnessFactor, 0.0, 1.0));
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
  std::vector<bool> visited(model_.nodes.size(), false);
  while (!stack.empty()) {
    auto [ni, parent] = stack.back();
    stack.pop_back();
    if (ni < 0 || ni >= static_cast<int>(model_.nodes.size())) Fail(file_, "node index " + std::to_string(ni) + " out of range");
    // Each node once (glTF nodes form disjoint trees): a cycle, or a node shared by many
    // parents, would multiply the mesh without bound.
    if (visited[static_cast<std::size_t>(ni)]) Fail(file_, "node " + std::to_string(ni) + " is reached twice (the node graph must be a tree)");
    visited[static_cast<std::size_t>(ni)] = true;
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

}  // namespace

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


namespace {

// Builds a tinygltf model of meshes: a single buffer of aligned views, accessors,
// embedded PNG images (one per distinct texture), one material per mesh material and one
// primitive per material in use.
class GltfWriter {
 public:
  GltfWriter(const fs::path& file, const std::string& generator) : file_(file) {
    model_.asset.version = "2.0";
    model_.asset.generator = generator;
  }
  // Adds `mesh` as a glTF mesh (its materials with `mr` = (metallic, roughness) per
  // material, or 0 / 0.8 when empty); returns its index.
  int AddMesh(const Mesh& mesh, const std::vector<std::pair<float, float>>& mr,
              const std::string& name);
  tinygltf::Model& model() { return model_; }
  // Closes the buffer and writes the file (.glb when `binary`).
  void Write(bool binary);

 private:
  int AddView(const void* bytes, std::size_t size, int target);
  int AddAccessor(int view, int comp_type, int type, std::size_t count, std::vector<double> mn,
                  std::vector<double> mx);
  // A float attribute of `components` per vertex (no min / max).
  int AddFloatAttribute(const std::vector<float>& values, int type, std::size_t count);
  std::map<std::string, int> AddVertexAttributes(const Mesh& mesh);
  void AddMaterials(const Mesh& mesh, const std::vector<std::pair<float, float>>& mr);
  int TextureIndex(const Texture* texture);

  const fs::path& file_;
  tinygltf::Model model_;
  tinygltf::Buffer buffer_;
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

int GltfWriter::AddFloatAttribute(const std::vector<float>& values, int type, std::size_t count) {
  return AddAccessor(AddView(values.data(), values.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                     TINYGLTF_COMPONENT_TYPE_FLOAT, type, count, {}, {});
}

std::map<std::string, int> GltfWriter::AddVertexAttributes(const Mesh& mesh) {
  std::map<std::string, int> attributes;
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
  attributes["POSITION"] = AddAccessor(AddView(pos.data(), pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                       TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n,
                                       {lo.x(), lo.y(), lo.z()}, {hi.x(), hi.y(), hi.z()});
  attributes["NORMAL"] = AddFloatAttribute(nor, TINYGLTF_TYPE_VEC3, n);
  if (!mesh.uvs.empty()) {
    std::vector<float> uv(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
      uv[2 * i] = mesh.uvs[i].x();
      uv[2 * i + 1] = 1.f - mesh.uvs[i].y();  // glTF: v down
    }
    attributes["TEXCOORD_0"] = AddFloatAttribute(uv, TINYGLTF_TYPE_VEC2, n);
  }
  if (!mesh.colors.empty()) {
    std::vector<float> col(3 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) col[3 * i + c] = SrgbToLinear(mesh.colors[i][c]);
    attributes["COLOR_0"] = AddFloatAttribute(col, TINYGLTF_TYPE_VEC3, n);
  }
  return attributes;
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

void GltfWriter::AddMaterials(const Mesh& mesh, const std::vector<std::pair<float, float>>& mr) {
  for (std::size_t k = 0; k < mesh.materials.size(); ++k) {
    const Material& m = mesh.materials[k];
    tinygltf::Material gm;
    gm.name = m.name;
    gm.pbrMetallicRoughness.baseColorFactor = {SrgbToLinear(m.base_color.x()), SrgbToLinear(m.base_color.y()),
                                               SrgbToLinear(m.base_color.z()), 1.0};
    gm.pbrMetallicRoughness.metallicFactor = k < mr.size() ? mr[k].first : 0.0;
    gm.pbrMetallicRoughness.roughnessFactor = k < mr.size() ? mr[k].second : 0.8;
    if (m.texture && !m.texture->empty()) {
      gm.pbrMetallicRoughness.baseColorTexture.index = TextureIndex(m.texture.get());
    }
    model_.materials.push_back(gm);
  }
}

int GltfWriter::AddMesh(const Mesh& mesh, const std::vector<std::pair<float, float>>& mr,
                        const std::string& name) {
  const std::map<std::string, int> attributes = AddVertexAttributes(mesh);
  const int first_material = static_cast<int>(model_.materials.size());
  AddMaterials(mesh, mr);
  tinygltf::Mesh gmesh;
  gmesh.name = name;
  for (std::size_t k = 0; k < mesh.materials.size(); ++k) {
    std::vector<std::uint32_t> idx;
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
      if (mesh.MaterialOf(f) != static_cast<int>(k)) continue;
      for (int c = 0; c < 3; ++c) idx.push_back(static_cast<std::uint32_t>(mesh.triangles[f][c]));
    }
    if (idx.empty()) continue;
    tinygltf::Primitive prim;
    prim.attributes = attributes;
    prim.material = first_material + static_cast<int>(k);
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.indices = AddAccessor(AddView(idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                               TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size(), {}, {});
    gmesh.primitives.push_back(prim);
  }
  model_.meshes.push_back(gmesh);
  return static_cast<int>(model_.meshes.size()) - 1;
}

void GltfWriter::Write(bool binary) {
  while (buffer_.data.size() % 4) buffer_.data.push_back(0);
  model_.buffers.push_back(buffer_);
  EnsureParent(file_);
  tinygltf::TinyGLTF writer;
  SetGltfCallbacks(&writer);
  if (!writer.WriteGltfSceneToFile(&model_, file_.string(), /*embedImages=*/true,
                                   /*embedBuffers=*/true, /*prettyPrint=*/!binary, binary)) {
    Fail(file_, "tinygltf could not write the file");
  }
}

std::vector<double> ColumnMajor(const Eigen::Matrix4d& m) {
  std::vector<double> out(16);
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) out[4 * c + r] = m(r, c);
  return out;
}

tinygltf::Value Extras(const std::vector<std::pair<std::string, double>>& extras) {
  tinygltf::Value::Object o;
  for (const auto& [key, value] : extras) o[key] = tinygltf::Value(value);
  return tinygltf::Value(o);
}

void AddCamerasAndLights(const GltfScene& scene, tinygltf::Model* model) {
  for (const GltfScene::Camera& c : scene.cameras) {
    tinygltf::Camera gc;
    gc.name = c.name;
    gc.type = "perspective";
    gc.perspective.yfov = c.yfov_rad;
    gc.perspective.aspectRatio = c.aspect;
    gc.perspective.znear = c.znear_m;
    gc.perspective.zfar = c.zfar_m;
    if (!c.extras.empty()) gc.extras = Extras(c.extras);
    model->cameras.push_back(gc);
  }
  for (const GltfScene::Light& l : scene.lights) {
    tinygltf::Light gl;
    gl.name = l.name;
    gl.type = l.type;
    gl.color = {l.color.x(), l.color.y(), l.color.z()};
    gl.intensity = l.intensity;
    if (!l.extras.empty()) gl.extras = Extras(l.extras);
    model->lights.push_back(gl);
  }
}

// The root node (0) and its children; checks the indices.
void AddNodes(const GltfScene& scene, const fs::path& file, const std::vector<int>& mesh_index,
              tinygltf::Model* model) {
  tinygltf::Node root;
  root.name = scene.root_name;
  if (!scene.root_matrix.isIdentity(0.0)) root.matrix = ColumnMajor(scene.root_matrix);
  model->nodes.push_back(root);
  for (const GltfScene::Node& n : scene.nodes) {
    const auto bad = [&](int i, std::size_t size) { return i < -1 || i >= static_cast<int>(size); };
    if (bad(n.mesh, mesh_index.size()) || bad(n.camera, scene.cameras.size()) ||
        bad(n.light, scene.lights.size())) {
      Fail(file, "SaveGltfScene: node \"" + n.name + "\" names a missing mesh, camera or light");
    }
    tinygltf::Node g;
    g.name = n.name;
    g.mesh = n.mesh >= 0 ? mesh_index[n.mesh] : -1;
    g.camera = n.camera;
    if (n.light >= 0) {
      tinygltf::Value::Object ext{{"light", tinygltf::Value(n.light)}};
      g.extensions["KHR_lights_punctual"] = tinygltf::Value(ext);
    }
    if (!n.parent_from_node.isIdentity(0.0)) g.matrix = ColumnMajor(n.parent_from_node);
    model->nodes[0].children.push_back(static_cast<int>(model->nodes.size()));
    model->nodes.push_back(g);
  }
  tinygltf::Scene s;
  s.name = scene.root_name;
  s.nodes = {0};
  if (!scene.scene_extras.empty()) {
    tinygltf::Value::Object o;
    for (const auto& [key, values] : scene.scene_extras) {
      tinygltf::Value::Array a;
      for (double v : values) a.emplace_back(v);
      o[key] = tinygltf::Value(a);
    }
    s.extras = tinygltf::Value(o);
  }
  model->scenes.push_back(s);
  model->defaultScene = 0;
}

}  // namespace
}  // namespace models_internal

void SaveGltf(const Mesh& mesh, const fs::path& file) {
  using models_internal::CheckMesh;
  using models_internal::Fail;
  using models_internal::Lower;
  CheckMesh(mesh, file);
  const std::string ext = Lower(file.extension().string());
  if (ext != ".gltf" && ext != ".glb") Fail(file, "SaveGltf: extension must be .gltf or .glb");
  models_internal::GltfWriter writer(file, "testbed models");
  writer.AddMesh(mesh, {}, "");
  tinygltf::Model& model = writer.model();
  model.nodes.push_back(tinygltf::Node());
  model.nodes.back().mesh = 0;
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  writer.Write(ext == ".glb");
}

void SaveGltfScene(const GltfScene& scene, const fs::path& file) {
  using models_internal::Fail;
  const std::string ext = models_internal::Lower(file.extension().string());
  if (ext != ".gltf" && ext != ".glb") Fail(file, "SaveGltfScene: extension must be .gltf or .glb");
  models_internal::GltfWriter writer(file, scene.generator);
  std::vector<int> mesh_index;
  for (const GltfScene::MeshRef& m : scene.meshes) {
    if (!m.mesh) Fail(file, "SaveGltfScene: mesh \"" + m.name + "\" is null");
    models_internal::CheckMesh(*m.mesh, file);
    mesh_index.push_back(writer.AddMesh(*m.mesh, m.metallic_roughness, m.name));
  }
  models_internal::AddCamerasAndLights(scene, &writer.model());
  models_internal::AddNodes(scene, file, mesh_index, &writer.model());
  writer.Write(ext == ".glb");
}

}  // namespace testbed
