// Model info: bounding box and the exact diameter (dual-tree branch and bound).
#include <algorithm>
#include <cmath>
#include <vector>

#include "models/model_library.h"

namespace testbed {
namespace {

// ---------------------------------------------------------------------------------------
// Exact diameter: dual-tree branch and bound over a kd-tree of the vertices. A pair of
// nodes is pruned only when the largest possible distance between their boxes is not
// larger than the best distance found so far, so the result is the exact maximum.
struct KdNode {
  Eigen::Vector3d lo, hi;
  int begin = 0, end = 0;  // range in the permuted point array
  int left = -1, right = -1;
};

class DiameterSolver {
 public:
  explicit DiameterSolver(std::vector<Eigen::Vector3d> pts) : p_(std::move(pts)) {
    nodes_.reserve(2 * p_.size() / kLeaf + 8);
    Build(0, static_cast<int>(p_.size()));
  }

  double Solve() {
    if (p_.size() < 2) return 0.0;
    // Lower bound from extreme points along many directions.
    std::vector<int> ext;
    const int kDirs = 64;
    for (int k = 0; k < kDirs; ++k) {
      // Fibonacci sphere directions (half sphere suffices for min and max).
      const double z = 1.0 - (k + 0.5) / kDirs;
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      const double phi = k * 2.399963229728653;
      const Eigen::Vector3d d(r * std::cos(phi), r * std::sin(phi), z);
      int imin = 0, imax = 0;
      double vmin = p_[0].dot(d), vmax = vmin;
      for (int i = 1; i < static_cast<int>(p_.size()); ++i) {
        const double v = p_[i].dot(d);
        if (v < vmin) { vmin = v; imin = i; }
        if (v > vmax) { vmax = v; imax = i; }
      }
      ext.push_back(imin);
      ext.push_back(imax);
    }
    best2_ = 0.0;
    for (int a : ext) {
      for (int b : ext) best2_ = std::max(best2_, (p_[a] - p_[b]).squaredNorm());
    }
    Recurse(0, 0);
    return std::sqrt(best2_);
  }

 private:
  static constexpr int kLeaf = 12;

  int Build(int begin, int end) {
    const int id = static_cast<int>(nodes_.size());
    nodes_.emplace_back();
    KdNode node;
    node.begin = begin;
    node.end = end;
    node.lo = node.hi = p_[begin];
    for (int i = begin + 1; i < end; ++i) {
      node.lo = node.lo.cwiseMin(p_[i]);
      node.hi = node.hi.cwiseMax(p_[i]);
    }
    if (end - begin > kLeaf) {
      int axis;
      (node.hi - node.lo).maxCoeff(&axis);
      const int mid = (begin + end) / 2;
      std::nth_element(p_.begin() + begin, p_.begin() + mid, p_.begin() + end,
                       [axis](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
                         return a[axis] < b[axis];
                       });
      node.left = Build(begin, mid);
      node.right = Build(mid, end);
    }
    nodes_[id] = node;
    return id;
  }

  double MaxDist2(const KdNode& a, const KdNode& b) const {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = std::max(a.hi[k] - b.lo[k], b.hi[k] - a.lo[k]);
      s += d * d;
    }
    return s;
  }

  void Recurse(int ia, int ib) {
    const KdNode& a = nodes_[ia];
    const KdNode& b = nodes_[ib];
    if (MaxDist2(a, b) <= best2_) return;
    if (a.left < 0 && b.left < 0) {
      for (int i = a.begin; i < a.end; ++i) {
        for (int j = (ia == ib ? i + 1 : b.begin); j < b.end; ++j) {
          const double d2 = (p_[i] - p_[j]).squaredNorm();
          if (d2 > best2_) best2_ = d2;
        }
      }
      return;
    }
    if (ia == ib) {
      Recurse(a.left, a.right);
      Recurse(a.left, a.left);
      Recurse(a.right, a.right);
      return;
    }
    // Split the larger node (or the inner one); visit the more promising pair first.
    const bool split_a = b.left < 0 || (a.left >= 0 && (a.end - a.begin) >= (b.end - b.begin));
    if (split_a) {
      const int c0 = a.left, c1 = a.right;
      if (MaxDist2(nodes_[c0], b) >= MaxDist2(nodes_[c1], b)) {
        Recurse(c0, ib);
        Recurse(c1, ib);
      } else {
        Recurse(c1, ib);
        Recurse(c0, ib);
      }
    } else {
      const int c0 = b.left, c1 = b.right;
      if (MaxDist2(a, nodes_[c0]) >= MaxDist2(a, nodes_[c1])) {
        Recurse(ia, c0);
        Recurse(ia, c1);
      } else {
        Recurse(ia, c1);
        Recurse(ia, c0);
      }
    }
  }

  std::vector<Eigen::Vector3d> p_;
  std::vector<KdNode> nodes_;
  double best2_ = 0.0;
};

}  // namespace

ModelInfo ComputeModelInfo(const Mesh& mesh) {
  ModelInfo info;
  if (mesh.positions.empty()) return info;
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(mesh.positions.size());
  Eigen::Vector3d lo = mesh.positions[0].cast<double>(), hi = lo;
  for (const Eigen::Vector3f& p : mesh.positions) {
    const Eigen::Vector3d q = p.cast<double>();
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
    pts.push_back(q);
  }
  info.min = lo;
  info.size = hi - lo;
  // Deduplicate so that the tree does not hold many identical seam copies.
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  info.diameter = DiameterSolver(std::move(pts)).Solve();
  return info;
}

}  // namespace testbed
