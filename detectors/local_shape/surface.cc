#include "detectors/local_shape/surface.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

namespace testbed {
namespace local_shape {
namespace {

std::uint64_t PackFloats(float a, float b) {
  std::uint32_t ua = 0, ub = 0;
  std::memcpy(&ua, &a, 4);
  std::memcpy(&ub, &b, 4);
  return (static_cast<std::uint64_t>(ua) << 32) | ub;
}

// Keeps the vertices referenced by `mesh.triangles`, renumbered in their old order.
void DropUnreferenced(Mesh* mesh) {
  std::vector<int> remap(mesh->positions.size(), -1);
  for (const Eigen::Vector3i& t : mesh->triangles)
    for (int k = 0; k < 3; ++k) remap[static_cast<size_t>(t[k])] = 0;
  std::vector<Eigen::Vector3f> kept;
  for (size_t i = 0; i < remap.size(); ++i) {
    if (remap[i] < 0) continue;
    remap[i] = static_cast<int>(kept.size());
    kept.push_back(mesh->positions[i]);
  }
  for (Eigen::Vector3i& t : mesh->triangles)
    for (int k = 0; k < 3; ++k) t[k] = remap[static_cast<size_t>(t[k])];
  mesh->positions = std::move(kept);
}

// 2D Delaunay of the z-normalised points, as triangles of indices into `pts`.
std::vector<Eigen::Vector3i> DelaunayZNormalised(const std::vector<Eigen::Vector3f>& pts, double scale) {
  std::vector<cv::Point2f> uv(pts.size());
  float x0 = std::numeric_limits<float>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (size_t i = 0; i < pts.size(); ++i) {
    uv[i] = cv::Point2f(static_cast<float>(scale * pts[i].x() / pts[i].z()),
                        static_cast<float>(scale * pts[i].y() / pts[i].z()));
    x0 = std::min(x0, uv[i].x), y0 = std::min(y0, uv[i].y);
    x1 = std::max(x1, uv[i].x), y1 = std::max(y1, uv[i].y);
  }
  if (pts.size() < 3) return {};
  cv::Subdiv2D subdiv(cv::Rect(static_cast<int>(std::floor(x0)) - 2, static_cast<int>(std::floor(y0)) - 2,
                               static_cast<int>(std::ceil(x1 - x0)) + 5, static_cast<int>(std::ceil(y1 - y0)) + 5));
  std::unordered_map<std::uint64_t, int> index_of;
  index_of.reserve(pts.size() * 2);
  for (size_t i = 0; i < uv.size(); ++i) {
    subdiv.insert(uv[i]);
    index_of.emplace(PackFloats(uv[i].x, uv[i].y), static_cast<int>(i));
  }
  std::vector<cv::Vec6f> tris;
  subdiv.getTriangleList(tris);
  std::vector<Eigen::Vector3i> out;
  out.reserve(tris.size());
  for (const cv::Vec6f& t : tris) {
    Eigen::Vector3i f;
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      const auto it = index_of.find(PackFloats(t[2 * k], t[2 * k + 1]));
      ok = it != index_of.end();
      if (ok) f[k] = it->second;
    }
    if (ok) out.push_back(f);
  }
  return out;
}

}  // namespace

Mesh SceneSurface(const OrganizedCloud& cloud, const Eigen::Isometry3d& world_from_cam,
                  const SceneSurfaceOptions& options) {
  Mesh mesh;
  const int s = std::max(1, options.stride_px);
  const Eigen::Isometry3f wfc = world_from_cam.cast<float>();
  for (int v = 0; v < cloud.height; v += s) {
    for (int u = 0; u < cloud.width; u += s) {
      if (!cloud.Valid(u, v)) continue;
      const Eigen::Vector3f& p = cloud.Point(u, v);
      if (options.table_margin_m > 0 && (wfc * p).z() < options.table_margin_m) continue;
      mesh.positions.push_back(p);
    }
  }
  // Pixel-like units (x/z times a focal-length scale) keep Subdiv2D's float maths well
  // conditioned; the triangulation is that of (x/z, y/z).
  std::vector<Eigen::Vector3i> tris = DelaunayZNormalised(mesh.positions, 1000.0);
  std::vector<float> longest(tris.size());
  std::vector<float> edges;
  edges.reserve(tris.size());
  for (size_t i = 0; i < tris.size(); ++i) {
    const Eigen::Vector3i& t = tris[i];
    float m = 0;
    for (int k = 0; k < 3; ++k) {
      const float e = (mesh.positions[static_cast<size_t>(t[k])] - mesh.positions[static_cast<size_t>(t[(k + 1) % 3])]).norm();
      m = std::max(m, e);
      edges.push_back(e);
    }
    longest[i] = m;
  }
  if (!edges.empty()) {
    std::nth_element(edges.begin(), edges.begin() + static_cast<long>(edges.size() / 2), edges.end());
    const float limit = static_cast<float>(options.max_edge_factor) * edges[edges.size() / 2];
    for (size_t i = 0; i < tris.size(); ++i)
      if (longest[i] <= limit) mesh.triangles.push_back(tris[i]);
  }
  DropUnreferenced(&mesh);
  mesh.ComputeVertexNormals();
  for (size_t i = 0; i < mesh.positions.size(); ++i)
    if (mesh.normals[i].dot(mesh.positions[i]) > 0) mesh.normals[i] = -mesh.normals[i];
  return mesh;
}

Mesh DenseModelSurface(const Mesh& in, double resolution_m) {
  Mesh out;
  std::unordered_map<std::uint64_t, int> weld;
  auto vertex = [&](const Eigen::Vector3f& p) {
    // 10 um cells, 21 bits per axis (+-10 m).
    auto q = [](float x) { return static_cast<std::uint64_t>(std::llround(x * 1e5) + (1ll << 20)) & 0x1FFFFFull; };
    const std::uint64_t key = (q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z());
    const auto it = weld.find(key);
    if (it != weld.end()) return it->second;
    const int id = static_cast<int>(out.positions.size());
    out.positions.push_back(p);
    weld.emplace(key, id);
    return id;
  };
  const float limit = static_cast<float>(resolution_m);
  // Longest-edge bisection until every edge is at most the resolution (welded midpoints
  // keep shared edges shared; T-junctions are harmless to the descriptors).
  std::vector<std::array<Eigen::Vector3f, 3>> stack;
  for (const Eigen::Vector3i& t : in.triangles) {
    const std::array<Eigen::Vector3f, 3> tri = {in.positions[static_cast<size_t>(t[0])],
                                                in.positions[static_cast<size_t>(t[1])],
                                                in.positions[static_cast<size_t>(t[2])]};
    if ((tri[1] - tri[0]).cross(tri[2] - tri[0]).norm() < 1e-12f) continue;  // degenerate
    stack.push_back(tri);
    while (!stack.empty()) {
      const std::array<Eigen::Vector3f, 3> f = stack.back();
      stack.pop_back();
      int k = 0;
      float longest = 0;
      for (int e = 0; e < 3; ++e) {
        const float len = (f[static_cast<size_t>((e + 1) % 3)] - f[static_cast<size_t>(e)]).norm();
        if (len > longest) longest = len, k = e;
      }
      if (longest <= limit) {
        out.triangles.emplace_back(vertex(f[0]), vertex(f[1]), vertex(f[2]));
        continue;
      }
      const Eigen::Vector3f& a = f[static_cast<size_t>(k)];
      const Eigen::Vector3f& b = f[static_cast<size_t>((k + 1) % 3)];
      const Eigen::Vector3f& c = f[static_cast<size_t>((k + 2) % 3)];
      const Eigen::Vector3f m = 0.5f * (a + b);
      stack.push_back({a, m, c});
      stack.push_back({m, b, c});
    }
  }
  out.ComputeVertexNormals();
  return out;
}

double MeshResolution(const Mesh& mesh) {
  double sum = 0;
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int k = 0; k < 3; ++k)
      sum += (mesh.positions[static_cast<size_t>(t[k])] - mesh.positions[static_cast<size_t>(t[(k + 1) % 3])]).norm();
  return mesh.triangles.empty() ? 0 : sum / (3.0 * static_cast<double>(mesh.triangles.size()));
}

double MeshArea(const Mesh& mesh) {
  double area = 0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.positions[static_cast<size_t>(t[0])];
    area += 0.5 * (mesh.positions[static_cast<size_t>(t[1])] - a).cross(mesh.positions[static_cast<size_t>(t[2])] - a).norm();
  }
  return area;
}

std::vector<int> VoxelSeeds(const std::vector<Eigen::Vector3f>& points, double voxel_m) {
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int count = 0, best = -1;
    double best_d = std::numeric_limits<double>::max();
  };
  std::unordered_map<std::uint64_t, Cell> cells;
  cells.reserve(points.size());
  auto key_of = [&](const Eigen::Vector3f& p) {
    auto q = [&](float x) {
      return static_cast<std::uint64_t>(static_cast<long long>(std::floor(x / voxel_m)) + (1ll << 20)) & 0x1FFFFFull;
    };
    return (q(p.x()) << 42) | (q(p.y()) << 21) | q(p.z());
  };
  for (const Eigen::Vector3f& p : points) {
    Cell& c = cells[key_of(p)];
    c.sum += p.cast<double>();
    ++c.count;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    Cell& c = cells[key_of(points[i])];
    const double d = (points[i].cast<double>() - c.sum / c.count).squaredNorm();
    if (d < c.best_d) c.best_d = d, c.best = static_cast<int>(i);
  }
  std::vector<int> seeds;
  seeds.reserve(cells.size());
  for (const auto& kv : cells) seeds.push_back(kv.second.best);
  std::sort(seeds.begin(), seeds.end());
  return seeds;
}

double VoxelForSeedCount(const std::vector<Eigen::Vector3f>& points, int seeds) {
  double lo = std::log(1e-4), hi = std::log(0.5);
  for (int it = 0; it < 16; ++it) {
    const double mid = 0.5 * (lo + hi);
    const int n = static_cast<int>(VoxelSeeds(points, std::exp(mid)).size());
    if (n > seeds) lo = mid; else hi = mid;
  }
  return std::exp(0.5 * (lo + hi));
}

}  // namespace local_shape
}  // namespace testbed
