// Mesh and texture files (model_io.h): LoadMesh's dispatch, textures, OBJ and PLY
// writers, and the helpers the assimp / glTF code shares (model_io_internal.h).
#include "models/model_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "models/image_decode.h"
#include "models/model_io_internal.h"

namespace testbed {
namespace fs = std::filesystem;
namespace models_internal {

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

Texture TextureFromRgbMat(const cv::Mat& rgb) {
  CV_Assert(rgb.type() == CV_8UC3);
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
  return TextureFromRgbMat(rgb);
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


fs::path TextureBeside(const fs::path& model, const std::string& name, const std::string& material) {
  const fs::path dir = model.parent_path();
  std::string rel = name;
  std::replace(rel.begin(), rel.end(), '\\', '/');
  fs::path tf = fs::path(rel).is_absolute() ? fs::path(rel) : dir / rel;
  if (!fs::exists(tf)) tf = dir / fs::path(rel).filename();
  if (!fs::exists(tf)) {
    Fail(model, "material '" + material + "' names texture '" + name + "' which does not exist (looked for " +
                    (dir / rel).string() + ")");
  }
  return tf;
}

JoinedVertices JoinVertices(const std::vector<VertexChannel>& ch, const std::vector<char>& used) {
  const std::size_t n = used.size();
  auto at = [&](const VertexChannel& c, std::size_t v) { return c.data + v * c.stride; };
  auto position_hash = [&](std::size_t v) {
    std::uint64_t h = 1469598103934665603ull;
    for (int k = 0; k < 3; ++k) {
      const float f = at(ch[0], v)[k] + 0.f;  // -0 and +0 alike (they compare equal)
      std::uint32_t u;
      std::memcpy(&u, &f, 4);
      h = (h ^ u) * 1099511628211ull;
    }
    return h ^ (h >> 29);
  };
  auto same_position = [&](std::size_t a, std::size_t b) { return std::equal(at(ch[0], a), at(ch[0], a) + 3, at(ch[0], b)); };
  auto close = [&](std::size_t a, std::size_t b) {  // assimp's areVerticesEqual: '>' lets NaN pass
    for (std::size_t c = 1; c < ch.size(); ++c) {
      float d2 = 0.f;
      for (int k = 0; k < ch[c].comps; ++k) {
        const float d = at(ch[c], a)[k] - at(ch[c], b)[k];
        d2 += d * d;
      }
      if (d2 > 1e-5f * 1e-5f) return false;
    }
    return true;
  };
  std::size_t cap = 16;
  while (cap < 2 * n) cap *= 2;
  std::vector<int> table(cap, -1);      // slot -> first joined vertex at a position
  std::vector<int> next_at_position;    // joined vertex -> the next one at its position
  JoinedVertices j;
  j.remap.assign(n, -1);
  for (std::size_t v = 0; v < n; ++v) {
    if (!used[v]) continue;
    std::size_t slot = position_hash(v) & (cap - 1);
    while (table[slot] >= 0 && !same_position(v, j.first[static_cast<std::size_t>(table[slot])]))
      slot = (slot + 1) & (cap - 1);
    int match = -1, last = -1;
    for (int u = table[slot]; u >= 0; u = next_at_position[static_cast<std::size_t>(u)]) {
      last = u;
      if (close(v, j.first[static_cast<std::size_t>(u)])) {
        match = u;
        break;
      }
    }
    if (match < 0) {
      match = static_cast<int>(j.first.size());
      j.first.push_back(static_cast<unsigned>(v));
      next_at_position.push_back(-1);
      if (last >= 0) next_at_position[static_cast<std::size_t>(last)] = match;
      else table[slot] = match;
    }
    j.remap[v] = match;
  }
  return j;
}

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


}  // namespace models_internal

using models_internal::CheckMesh;
using models_internal::EnsureParent;
using models_internal::Fail;
using models_internal::Lower;
using models_internal::MatFromTexture;
using models_internal::TextureFromMat;

namespace {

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


std::string SafeName(const std::string& s, const std::string& fallback) {
  std::string r;
  for (char c : s) r += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return r.empty() ? fallback : r;
}


}  // namespace

Texture LoadTexture(const fs::path& file) {
  if (!fs::is_regular_file(file)) Fail(file, "texture file does not exist");
  cv::Mat img;
  try {
    img = ReadImageFile(file, cv::IMREAD_UNCHANGED);
  } catch (const std::runtime_error& e) {
    Fail(file, std::string("cannot decode texture image (") + e.what() + ")");
  }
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
  Mesh m = (ext == ".gltf" || ext == ".glb") ? models_internal::LoadWithTinyGltf(file, scale)
            : ext == ".ply"                     ? models_internal::LoadPly(file, scale)
            : ext == ".obj"                     ? models_internal::LoadObj(file, scale)
                                                : models_internal::LoadWithAssimp(file, scale);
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
