#pragma once
// Template part of constellation.h (the training enumeration of constellations).
#include <functional>

namespace testbed::edgelets {

template <typename Visit>
int ForEachConstellation(NeighbourIndex& index, const std::vector<Edgelet>& e, const Path& path, double eps,
                         int max_per_start, Visit&& visit) {
  const int n = path.n;
  int total = 0;
  std::array<int, kMaxEdgelets> idx{};
  std::vector<std::vector<int>> cand(n);
  for (int start = 0; start < index.Size(); ++start) {
    for (int side = 0; side < 2; ++side) {
      int found = 0;
      idx[0] = start;
      // Depth-first over the path; dir = direction of v_k.
      std::function<void(int, double)> dfs = [&](int k, double dir) {
        if (found >= max_per_start) return;
        if (k == n) {
          visit(idx.data());
          ++found;
          return;
        }
        std::vector<int> c;
        index.Cone(idx[k - 1], dir, eps, &c);
        for (int j : c) {
          bool used = false;
          for (int q = 0; q < k; ++q) used |= idx[q] == j;
          if (used) continue;
          idx[k] = j;
          dfs(k + 1, k < n - 1 ? dir + path.theta[k] : dir);
          if (found >= max_per_start) return;
        }
      };
      dfs(1, FirstDirection(e[start], path, side));
      total += found;
    }
  }
  return total;
}

}  // namespace testbed::edgelets
