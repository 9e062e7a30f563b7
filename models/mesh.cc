#include "models/mesh.h"

#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <sstream>

namespace testbed {

Eigen::Vector3f Texture::Sample(float u, float v) const {
  if (empty() || rgb.size() < static_cast<std::size_t>(width) * height * 3) {
    return Eigen::Vector3f(1.f, 1.f, 1.f);
  }
  if (!std::isfinite(u) || !std::isfinite(v)) return Eigen::Vector3f(1.f, 1.f, 1.f);
  // Texel centres at (i + 0.5) / width; v = 1 is the top of row 0.
  const float x = u * static_cast<float>(width) - 0.5f;
  const float y = (1.f - v) * static_cast<float>(height) - 0.5f;
  const float fx = std::floor(x);
  const float fy = std::floor(y);
  const float ax = x - fx;
  const float ay = y - fy;
  auto wrap = [](long i, int n) {
    long r = i % n;
    return static_cast<int>(r < 0 ? r + n : r);
  };
  const int x0 = wrap(static_cast<long>(fx), width);
  const int x1 = wrap(static_cast<long>(fx) + 1, width);
  const int y0 = wrap(static_cast<long>(fy), height);
  const int y1 = wrap(static_cast<long>(fy) + 1, height);
  auto px = [&](int xi, int yi) {
    const std::uint8_t* p = &rgb[(static_cast<std::size_t>(yi) * width + xi) * 3];
    return Eigen::Vector3f(p[0], p[1], p[2]);
  };
  const Eigen::Vector3f c = (1.f - ay) * ((1.f - ax) * px(x0, y0) + ax * px(x1, y0)) +
                            ay * ((1.f - ax) * px(x0, y1) + ax * px(x1, y1));
  return c / 255.f;
}

void Mesh::ComputeVertexNormals() {
  normals.assign(positions.size(), Eigen::Vector3f::Zero());
  for (const Eigen::Vector3i& t : triangles) {
    const Eigen::Vector3f& a = positions[t[0]];
    const Eigen::Vector3f& b = positions[t[1]];
    const Eigen::Vector3f& c = positions[t[2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);  // length = 2 * area
    normals[t[0]] += n;
    normals[t[1]] += n;
    normals[t[2]] += n;
  }
  for (Eigen::Vector3f& n : normals) {
    const float len = n.norm();
    if (len > 0.f && std::isfinite(len)) {
      n /= len;
    } else {
      n = Eigen::Vector3f(0.f, 0.f, 1.f);
    }
  }
}

Eigen::AlignedBox3f Mesh::BoundingBox() const {
  Eigen::AlignedBox3f box;  // empty
  for (const Eigen::Vector3f& p : positions) box.extend(p);
  return box;
}

void Mesh::Append(const Mesh& other, const Eigen::Isometry3f& this_from_other) {
  const int vbase = static_cast<int>(positions.size());
  const std::size_t fbase = triangles.size();
  const bool this_empty = positions.empty() && triangles.empty();
  // Keep per-vertex arrays aligned: when one side has an attribute and the other lacks it,
  // fill the missing part with defaults.
  const bool want_uvs = !uvs.empty() || !other.uvs.empty();
  const bool want_colors = !colors.empty() || !other.colors.empty();
  const bool want_normals = !normals.empty() || !other.normals.empty();
  if (want_uvs && uvs.empty()) uvs.assign(positions.size(), Eigen::Vector2f::Zero());
  if (want_colors && colors.empty()) {
    colors.assign(positions.size(), Eigen::Vector3f(1.f, 1.f, 1.f));
  }
  if (want_normals && normals.size() != positions.size()) {
    ComputeVertexNormals();
  }

  const Eigen::Matrix3f r = this_from_other.linear();
  for (const Eigen::Vector3f& p : other.positions) positions.push_back(this_from_other * p);
  if (want_normals) {
    if (other.normals.size() == other.positions.size()) {
      for (const Eigen::Vector3f& n : other.normals) normals.push_back((r * n).normalized());
    } else {
      Mesh tmp;
      tmp.positions = other.positions;
      tmp.triangles = other.triangles;
      tmp.ComputeVertexNormals();
      for (const Eigen::Vector3f& n : tmp.normals) normals.push_back((r * n).normalized());
    }
  }
  if (want_uvs) {
    if (other.uvs.size() == other.positions.size()) {
      uvs.insert(uvs.end(), other.uvs.begin(), other.uvs.end());
    } else {
      uvs.resize(positions.size(), Eigen::Vector2f::Zero());
    }
  }
  if (want_colors) {
    if (other.colors.size() == other.positions.size()) {
      colors.insert(colors.end(), other.colors.begin(), other.colors.end());
    } else {
      colors.resize(positions.size(), Eigen::Vector3f(1.f, 1.f, 1.f));
    }
  }
  for (const Eigen::Vector3i& t : other.triangles) {
    triangles.push_back(t + Eigen::Vector3i::Constant(vbase));
  }

  // Materials: this mesh's material list grows by other's (at least one each).
  int mbase = static_cast<int>(materials.size());
  if (this_empty && materials.empty()) {
    mbase = 0;
  } else if (materials.empty()) {
    materials.push_back(Material{});  // this mesh's implicit default material
    mbase = 1;
  }
  const bool need_face_material =
      !face_material.empty() || !other.face_material.empty() || mbase != 0 ||
      other.materials.size() > 1;
  if (need_face_material && face_material.empty()) face_material.assign(fbase, 0);
  if (other.materials.empty()) {
    materials.push_back(Material{});
  } else {
    materials.insert(materials.end(), other.materials.begin(), other.materials.end());
  }
  if (need_face_material) {
    for (std::size_t f = 0; f < other.triangles.size(); ++f) {
      face_material.push_back(mbase + other.MaterialOf(f));
    }
  }
}

void Mesh::Scale(float s) {
  for (Eigen::Vector3f& p : positions) p *= s;
  if (s < 0.f) {
    for (Eigen::Vector3f& n : normals) n = -n;
  }
}

bool Mesh::IsValid(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return false;
  };
  const std::size_t n = positions.size();
  if (normals.size() != n) {
    return fail("normals has " + std::to_string(normals.size()) + " entries, positions " +
                std::to_string(n));
  }
  if (!uvs.empty() && uvs.size() != n) {
    return fail("uvs has " + std::to_string(uvs.size()) + " entries, positions " +
                std::to_string(n));
  }
  if (!colors.empty() && colors.size() != n) {
    return fail("colors has " + std::to_string(colors.size()) + " entries, positions " +
                std::to_string(n));
  }
  if (materials.empty()) return fail("no materials");
  if (!face_material.empty() && face_material.size() != triangles.size()) {
    return fail("face_material has " + std::to_string(face_material.size()) +
                " entries, triangles " + std::to_string(triangles.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!positions[i].allFinite()) return fail("position " + std::to_string(i) + " not finite");
    if (!normals[i].allFinite()) return fail("normal " + std::to_string(i) + " not finite");
  }
  for (std::size_t f = 0; f < triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int idx = triangles[f][k];
      if (idx < 0 || static_cast<std::size_t>(idx) >= n) {
        return fail("triangle " + std::to_string(f) + " index " + std::to_string(idx) +
                    " out of range [0, " + std::to_string(n) + ")");
      }
    }
  }
  for (std::size_t f = 0; f < face_material.size(); ++f) {
    const int m = face_material[f];
    if (m < 0 || static_cast<std::size_t>(m) >= materials.size()) {
      return fail("face_material[" + std::to_string(f) + "] = " + std::to_string(m) +
                  " out of range [0, " + std::to_string(materials.size()) + ")");
    }
  }
  for (std::size_t m = 0; m < materials.size(); ++m) {
    const auto& t = materials[m].texture;
    if (t && !t->empty() &&
        t->rgb.size() != static_cast<std::size_t>(t->width) * t->height * 3) {
      return fail("material " + std::to_string(m) + " texture has " +
                  std::to_string(t->rgb.size()) + " bytes, expected width*height*3");
    }
    if (t && !t->empty() && uvs.empty()) {
      return fail("material " + std::to_string(m) + " is textured but the mesh has no uvs");
    }
  }
  return true;
}

Mesh SubdivideMidpoint(const Mesh& mesh) {
  Mesh out = mesh;
  out.triangles.clear();
  out.triangles.reserve(mesh.triangles.size() * 4);
  out.face_material.clear();
  if (!mesh.face_material.empty()) out.face_material.reserve(mesh.face_material.size() * 4);
  std::unordered_map<std::uint64_t, int> midpoint;
  midpoint.reserve(mesh.triangles.size() * 2);
  auto mid = [&](int a, int b) {
    const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint32_t>(std::max(a, b));
    auto [it, fresh] = midpoint.emplace(key, static_cast<int>(out.positions.size()));
    if (!fresh) return it->second;
    out.positions.push_back(0.5f * (mesh.positions[a] + mesh.positions[b]));
    if (!mesh.normals.empty()) {
      const Eigen::Vector3f n = mesh.normals[a] + mesh.normals[b];
      out.normals.push_back(n.squaredNorm() > 0 ? n.normalized() : mesh.normals[a]);
    }
    if (!mesh.uvs.empty()) out.uvs.push_back(0.5f * (mesh.uvs[a] + mesh.uvs[b]));
    if (!mesh.colors.empty()) out.colors.push_back(0.5f * (mesh.colors[a] + mesh.colors[b]));
    return it->second;
  };
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
    out.triangles.emplace_back(t[0], ab, ca);
    out.triangles.emplace_back(ab, t[1], bc);
    out.triangles.emplace_back(ca, bc, t[2]);
    out.triangles.emplace_back(ab, bc, ca);
    if (!mesh.face_material.empty()) out.face_material.insert(out.face_material.end(), 4, mesh.face_material[f]);
  }
  return out;
}

}  // namespace testbed
