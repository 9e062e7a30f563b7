// Mesh primitives (primitives.h).
#include "models/primitives.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace testbed {

void SetSingleColor(Mesh* mesh, const Eigen::Vector3f& color) {
  Material m;
  m.name = mesh->materials.empty() ? "plain" : mesh->materials[0].name;
  m.base_color = color;
  mesh->materials = {m};
  mesh->face_material.clear();
  mesh->colors.clear();
}

Polygon2 CirclePolygon(const Eigen::Vector2f& centre, float radius, int n) {
  Polygon2 p;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    p.push_back(centre + radius * Eigen::Vector2f(static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))));
  }
  return p;
}

Mesh MakeBox(const Eigen::Vector3f& size, const std::array<Eigen::Vector4f, 6>* face_uv_rects) {
  Mesh m;
  const Eigen::Vector3f h = size / 2;
  // normal, right, up per face (+x, -x, +y, -y, +z, -z); right = -normal x up... seen from outside.
  const Eigen::Vector3f X = Eigen::Vector3f::UnitX(), Y = Eigen::Vector3f::UnitY(), Z = Eigen::Vector3f::UnitZ();
  const Eigen::Vector3f n[6] = {X, -X, Y, -Y, Z, -Z};
  const Eigen::Vector3f r[6] = {Y, -Y, -X, X, X, -X};
  const Eigen::Vector3f u[6] = {Z, Z, Z, Z, Y, Y};
  for (int f = 0; f < 6; ++f) {
    const int base = static_cast<int>(m.positions.size());
    const Eigen::Vector3f c = n[f].cwiseProduct(h);
    const float hr = r[f].cwiseAbs().dot(h), hu = u[f].cwiseAbs().dot(h);
    const float s[4] = {-1, 1, 1, -1}, t[4] = {-1, -1, 1, 1};
    for (int k = 0; k < 4; ++k) {
      m.positions.push_back(c + s[k] * hr * r[f] + t[k] * hu * u[f]);
      m.normals.push_back(n[f]);
      if (face_uv_rects) {
        const Eigen::Vector4f& q = (*face_uv_rects)[f];
        m.uvs.emplace_back(s[k] < 0 ? q[0] : q[2], t[k] < 0 ? q[1] : q[3]);
      }
    }
    m.triangles.emplace_back(base, base + 1, base + 2);
    m.triangles.emplace_back(base, base + 2, base + 3);
  }
  m.materials.push_back(Material{});
  return m;
}

Mesh MakeCylinder(float radius, float height, int segments, const Eigen::Vector4f* side_uv,
                  const Eigen::Vector4f* top_uv, const Eigen::Vector4f* bottom_uv) {
  Mesh m;
  const bool uv = side_uv || top_uv || bottom_uv;
  const Eigen::Vector4f su = side_uv ? *side_uv : Eigen::Vector4f(0, 0, 1, 1);
  const Eigen::Vector4f tu = top_uv ? *top_uv : Eigen::Vector4f(0, 0, 1, 1);
  const Eigen::Vector4f bu = bottom_uv ? *bottom_uv : Eigen::Vector4f(0, 0, 1, 1);
  // Side: segments + 1 columns (seam duplicated for the UVs).
  for (int i = 0; i <= segments; ++i) {
    const double a = 2.0 * M_PI * (i % segments) / segments;
    const float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
    const float uu = su[0] + (su[2] - su[0]) * static_cast<float>(i) / segments;
    for (int k = 0; k < 2; ++k) {
      m.positions.emplace_back(radius * c, radius * s, k * height);
      m.normals.emplace_back(c, s, 0.f);
      if (uv) m.uvs.emplace_back(uu, k == 0 ? su[1] : su[3]);
    }
  }
  for (int i = 0; i < segments; ++i) {
    const int a = 2 * i, b = 2 * (i + 1);
    m.triangles.emplace_back(a, b, b + 1);
    m.triangles.emplace_back(a, b + 1, a + 1);
  }
  // Caps: centre fan.
  for (int k = 0; k < 2; ++k) {
    const float z = k * height;
    const Eigen::Vector3f nz(0, 0, k == 0 ? -1.f : 1.f);
    const Eigen::Vector4f& q = k == 0 ? bu : tu;
    const int centre = static_cast<int>(m.positions.size());
    m.positions.emplace_back(0.f, 0.f, z);
    m.normals.push_back(nz);
    if (uv) m.uvs.emplace_back((q[0] + q[2]) / 2, (q[1] + q[3]) / 2);
    for (int i = 0; i < segments; ++i) {
      const double a = 2.0 * M_PI * i / segments;
      const float c = static_cast<float>(std::cos(a)), s = static_cast<float>(std::sin(a));
      m.positions.emplace_back(radius * c, radius * s, z);
      m.normals.push_back(nz);
      // Bottom seen from below is mirrored: flip u so the print reads correctly.
      const float cu = k == 0 ? -c : c;
      if (uv) m.uvs.emplace_back((q[0] + q[2]) / 2 + cu * (q[2] - q[0]) / 2, (q[1] + q[3]) / 2 + s * (q[3] - q[1]) / 2);
    }
    for (int i = 0; i < segments; ++i) {
      const int a = centre + 1 + i, b = centre + 1 + (i + 1) % segments;
      if (k == 0) m.triangles.emplace_back(centre, b, a);
      else m.triangles.emplace_back(centre, a, b);
    }
  }
  m.materials.push_back(Material{});
  return m;
}

namespace {
double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
double SignedArea(const Polygon2& p) {
  double s = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i];
    const auto& b = p[(i + 1) % p.size()];
    s += static_cast<double>(a.x()) * b.y() - static_cast<double>(b.x()) * a.y();
  }
  return s / 2;
}
// Proper intersection of segments (p1,p2) and (q1,q2), ignoring shared endpoints.
bool SegmentsCross(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2, const Eigen::Vector2d& q1,
                   const Eigen::Vector2d& q2) {
  const double eps = 1e-15;
  if ((p1 - q1).norm() < 1e-12 || (p1 - q2).norm() < 1e-12 || (p2 - q1).norm() < 1e-12 ||
      (p2 - q2).norm() < 1e-12) {
    return false;
  }
  const double d1 = Cross2(p2 - p1, q1 - p1), d2 = Cross2(p2 - p1, q2 - p1);
  const double d3 = Cross2(q2 - q1, p1 - q1), d4 = Cross2(q2 - q1, p2 - q1);
  return ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) &&
         ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps));
}
}  // namespace

namespace {

// The rings of a polygon with holes as indices into one point array: the outer ring
// counter-clockwise first, then each hole clockwise.
struct Rings {
  std::vector<Eigen::Vector2d> pts;
  std::vector<std::vector<int>> rings;
};

Rings OrientedRings(const Polygon2& outer, const std::vector<Polygon2>& holes) {
  Rings r;
  auto add_ring = [&](const Polygon2& p, bool ccw) {
    Polygon2 q = p;
    if ((SignedArea(q) > 0) != ccw) std::reverse(q.begin(), q.end());
    std::vector<int> ring;
    for (const auto& v : q) {
      ring.push_back(static_cast<int>(r.pts.size()));
      r.pts.push_back(v.cast<double>());
    }
    r.rings.push_back(ring);
  };
  if (outer.size() < 3) throw std::invalid_argument("TriangulatePolygon: outer ring has fewer than 3 points");
  add_ring(outer, true);
  for (const auto& h : holes) {
    if (h.size() < 3) throw std::invalid_argument("TriangulatePolygon: hole has fewer than 3 points");
    add_ring(h, false);
  }
  return r;
}

// True if the segment (M, P) crosses an edge of `poly` or of a hole not merged yet.
bool BridgeBlocked(const Rings& r, const std::vector<int>& poly, const std::vector<bool>& merged,
                   const Eigen::Vector2d& M, const Eigen::Vector2d& P) {
  const auto& pts = r.pts;
  for (std::size_t e = 0; e < poly.size(); ++e) {
    if (SegmentsCross(M, P, pts[poly[e]], pts[poly[(e + 1) % poly.size()]])) return true;
  }
  for (std::size_t k = 1; k < r.rings.size(); ++k) {
    if (merged[k]) continue;
    const auto& rr = r.rings[k];
    for (std::size_t e = 0; e < rr.size(); ++e) {
      if (SegmentsCross(M, P, pts[rr[e]], pts[rr[(e + 1) % rr.size()]])) return true;
    }
  }
  return false;
}

// The closest vertex of `poly` visible from M whose corner the bridge enters inside the
// polygon; -1 if there is none.
int BridgeVertex(const Rings& r, const std::vector<int>& poly, const std::vector<bool>& merged,
                 const Eigen::Vector2d& M) {
  const auto& pts = r.pts;
  int best = -1;
  double best_d = 1e300;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Eigen::Vector2d P = pts[poly[k]];
    const double d = (P - M).squaredNorm();
    if (d >= best_d) continue;
    bool blocked = BridgeBlocked(r, poly, merged, M, P);
    // The bridge must leave P into the polygon interior (inside the corner at P).
    if (!blocked) {
      const Eigen::Vector2d prev = pts[poly[(k + poly.size() - 1) % poly.size()]];
      const Eigen::Vector2d next = pts[poly[(k + 1) % poly.size()]];
      const Eigen::Vector2d dir = M - P;
      const bool convex = Cross2(P - prev, next - P) >= 0;
      const double c1 = Cross2(next - P, dir), c2 = Cross2(dir, prev - P);
      const bool inside = convex ? (c1 > 0 && c2 > 0) : !(c1 <= 0 && c2 <= 0);
      blocked = !inside;
    }
    if (!blocked) {
      best = static_cast<int>(k);
      best_d = d;
    }
  }
  return best;
}

// One ring: the outer ring with every hole bridged in, rightmost hole first.
std::vector<int> BridgeHoles(const Rings& r) {
  const auto& pts = r.pts;
  const auto& rings = r.rings;
  std::vector<int> poly = rings[0];
  std::vector<int> order;
  for (std::size_t h = 1; h < rings.size(); ++h) order.push_back(static_cast<int>(h));
  auto max_x = [&](int h) {
    double m = -1e300;
    for (int i : rings[h]) m = std::max(m, pts[i].x());
    return m;
  };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return max_x(a) > max_x(b); });
  std::vector<bool> merged(rings.size(), false);
  merged[0] = true;
  for (int h : order) {
    const std::vector<int>& ring = rings[h];
    // Hole vertex with the largest x.
    int mi = 0;
    for (std::size_t k = 1; k < ring.size(); ++k) {
      if (pts[ring[k]].x() > pts[ring[mi]].x()) mi = static_cast<int>(k);
    }
    const int best = BridgeVertex(r, poly, merged, pts[ring[mi]]);
    if (best < 0) throw std::runtime_error("TriangulatePolygon: cannot bridge a hole (holes overlap the outline?)");
    std::vector<int> np(poly.begin(), poly.begin() + best + 1);
    for (std::size_t k = 0; k <= ring.size(); ++k) np.push_back(ring[(mi + k) % ring.size()]);
    np.insert(np.end(), poly.begin() + best, poly.end());
    poly = np;
    merged[h] = true;
  }
  return poly;
}

// Ear clipping of one (bridged) ring; zero-area triangles dropped.
std::vector<Eigen::Vector3i> ClipEars(const std::vector<Eigen::Vector2d>& pts, std::vector<int> v) {
  std::vector<Eigen::Vector3i> tris;
  auto in_tri = [](const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    const double d1 = Cross2(b - a, p - a), d2 = Cross2(c - b, p - b), d3 = Cross2(a - c, p - c);
    return d1 >= 0 && d2 >= 0 && d3 >= 0;
  };
  int guard = 0;
  std::size_t i = 0;
  while (v.size() > 3 && guard < 100000) {
    ++guard;
    const std::size_t n = v.size();
    const int ia = v[(i + n - 1) % n], ib = v[i % n], ic = v[(i + 1) % n];
    const Eigen::Vector2d &a = pts[ia], &b = pts[ib], &c = pts[ic];
    bool ear = Cross2(b - a, c - b) > 1e-18;
    if (ear) {
      for (std::size_t k = 0; k < n && ear; ++k) {
        const int ik = v[k];
        if (ik == ia || ik == ib || ik == ic) continue;
        const Eigen::Vector2d& p = pts[ik];
        if ((p - a).norm() < 1e-12 || (p - b).norm() < 1e-12 || (p - c).norm() < 1e-12) continue;
        if (in_tri(p, a, b, c)) ear = false;
      }
    }
    if (ear) {
      tris.emplace_back(ia, ib, ic);
      v.erase(v.begin() + static_cast<long>(i % n));
      i = i % v.size();
      guard = 0;
    } else {
      i = (i + 1) % n;
      if (guard > static_cast<int>(3 * n)) {
        // Degenerate remainder: clip the flattest corner to make progress.
        tris.emplace_back(ia, ib, ic);
        v.erase(v.begin() + static_cast<long>(i % v.size()));
        guard = 0;
      }
    }
  }
  if (v.size() == 3) tris.emplace_back(v[0], v[1], v[2]);
  // Drop zero-area triangles.
  std::vector<Eigen::Vector3i> out;
  for (const auto& t : tris) {
    if (std::abs(Cross2(pts[t[1]] - pts[t[0]], pts[t[2]] - pts[t[0]])) > 1e-16) out.push_back(t);
  }
  return out;
}

}  // namespace

std::vector<Eigen::Vector3i> TriangulatePolygon(const Polygon2& outer_in, const std::vector<Polygon2>& holes_in,
                                                std::vector<Eigen::Vector2f>* points_out) {
  const Rings r = OrientedRings(outer_in, holes_in);
  if (points_out) {
    points_out->clear();
    for (const auto& p : r.pts) points_out->push_back(p.cast<float>());
  }
  return ClipEars(r.pts, BridgeHoles(r));
}

Mesh ExtrudePolygon(const Polygon2& outer, const std::vector<Polygon2>& holes, float z0, float z1) {
  std::vector<Eigen::Vector2f> pts;
  const std::vector<Eigen::Vector3i> tris = TriangulatePolygon(outer, holes, &pts);
  Mesh m;
  // Caps.
  for (int k = 0; k < 2; ++k) {
    const int base = static_cast<int>(m.positions.size());
    const float z = k == 0 ? z0 : z1;
    for (const auto& p : pts) {
      m.positions.emplace_back(p.x(), p.y(), z);
      m.normals.emplace_back(0.f, 0.f, k == 0 ? -1.f : 1.f);
    }
    for (const auto& t : tris) {
      if (k == 0) m.triangles.emplace_back(base + t[0], base + t[2], base + t[1]);
      else m.triangles.emplace_back(base + t[0], base + t[1], base + t[2]);
    }
  }
  // Sides (flat shaded): outer CCW, holes CW, so the normal (d.y, -d.x) points outwards.
  auto side = [&](Polygon2 ring, bool ccw) {
    if ((SignedArea(ring) > 0) != ccw) std::reverse(ring.begin(), ring.end());
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Eigen::Vector2f a = ring[i], b = ring[(i + 1) % ring.size()];
      const Eigen::Vector2f d = (b - a).normalized();
      const Eigen::Vector3f n(d.y(), -d.x(), 0.f);
      const int base = static_cast<int>(m.positions.size());
      m.positions.emplace_back(a.x(), a.y(), z0);
      m.positions.emplace_back(b.x(), b.y(), z0);
      m.positions.emplace_back(b.x(), b.y(), z1);
      m.positions.emplace_back(a.x(), a.y(), z1);
      for (int k = 0; k < 4; ++k) m.normals.push_back(n);
      m.triangles.emplace_back(base, base + 1, base + 2);
      m.triangles.emplace_back(base, base + 2, base + 3);
    }
  };
  side(outer, true);
  for (const auto& h : holes) side(h, false);
  if (z1 < z0) {
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
    for (auto& n : m.normals) n = -n;
  }
  m.materials.push_back(Material{});
  return m;
}

}  // namespace testbed
