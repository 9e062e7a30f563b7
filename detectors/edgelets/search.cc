#include "detectors/edgelets/search.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_set>

#include "core/random.h"

namespace testbed::edgelets {
namespace {

using Affine2 = Eigen::Matrix<double, 2, 3>;

// Uniform grid over the test edgelets for the closest-edgelet look-ups of ICE.
class EdgeletGrid {
 public:
  EdgeletGrid(const std::vector<Edgelet>& e, double cell_px) : e_(e), cell_(cell_px) {
    float mx = 1, my = 1;
    for (const Edgelet& x : e) mx = std::max(mx, x.x), my = std::max(my, x.y);
    w_ = static_cast<int>(mx / cell_) + 1;
    h_ = static_cast<int>(my / cell_) + 1;
    cells_.assign(static_cast<std::size_t>(w_) * h_, {});
    for (int i = 0; i < static_cast<int>(e.size()); ++i)
      cells_[static_cast<std::size_t>(int(e[i].y / cell_)) * w_ + int(e[i].x / cell_)].push_back(i);
  }
  // Closest alive edgelet by eq. 2 with distance < beta; -1 if none.
  int Closest(const Edgelet& q, const std::vector<char>& alive, double beta, double lambda, double* dist,
              long long* work) const {
    int best = -1;
    double bd = beta;
    const int gx = static_cast<int>(std::floor(q.x / cell_)), gy = static_cast<int>(std::floor(q.y / cell_));
    for (int y = std::max(0, gy - 1); y <= std::min(h_ - 1, gy + 1); ++y) {
      for (int x = std::max(0, gx - 1); x <= std::min(w_ - 1, gx + 1); ++x) {
        for (int j : cells_[static_cast<std::size_t>(y) * w_ + x]) {
          ++*work;
          if (!alive[j]) continue;
          const double d = EdgeletDistance(q, e_[j], lambda);
          if (d < bd) bd = d, best = j;
        }
      }
    }
    *dist = bd;
    return best;
  }

 private:
  const std::vector<Edgelet>& e_;
  double cell_;
  int w_ = 1, h_ = 1;
  std::vector<std::vector<int>> cells_;
};

bool AffineIsPlausible(const Affine2& a, const SearchOptions& o) {
  const Eigen::Matrix2d m = a.leftCols<2>();
  if (m.determinant() <= 0) return false;  // no mirror images
  Eigen::JacobiSVD<Eigen::Matrix2d> svd(m);
  const double s1 = svd.singularValues()(0), s2 = svd.singularValues()(1);
  if (s2 <= 1e-9) return false;
  const double scale = std::sqrt(s1 * s2);
  return scale >= o.min_scale && scale <= o.max_scale && s1 / s2 <= o.max_anisotropy;
}

struct Ctx {
  const std::vector<Edgelet>& test;
  std::vector<char>& alive;
  const std::vector<ViewModel>& views;
  const SearchOptions& o;
  const EdgeletGrid& grid;
  Budget& budget;
  SearchStats& stats;
};

// ICE from an initial affine map; fills the hit's refined map, cost E (eq. 3) and
// explained edgelets. False when the map is implausible.
bool Verify(Ctx& c, int view_index, Affine2 h, Hit* hit) {
  const ViewModel& view = c.views[view_index];
  const int nv = static_cast<int>(view.edgelets.size());
  std::vector<int> tau(nv, -1);
  std::vector<double> dist(nv, c.o.beta_px);
  if (!AffineIsPlausible(h, c.o)) return false;
  for (int it = 0; it <= c.o.ice_iterations; ++it) {
    std::vector<Eigen::Vector2d> p, q;
    bool changed = false;
    for (int i = 0; i < nv; ++i) {
      const Edgelet m = MapEdgelet(h, view.edgelets[i]);
      const int j = c.grid.Closest(m, c.alive, c.o.beta_px, c.o.lambda_px_per_rad, &dist[i], &c.budget.work);
      changed |= j != tau[i];
      tau[i] = j;
      if (j < 0) continue;
      p.emplace_back(view.edgelets[i].x, view.edgelets[i].y);
      q.emplace_back(c.test[j].x, c.test[j].y);
    }
    // Early reject: the initial map must already explain a fair part of the view.
    if (it == 0 && p.size() < 0.5 * c.o.min_matched_fraction * nv) return false;
    if (it == c.o.ice_iterations || !changed || p.size() < 4) break;
    // A refit onto wrong closest edgelets can drift into a degenerate map (a thin object's
    // correspondences along one line): keep the last plausible map and its correspondences.
    Affine2 refined;
    if (!FitAffine(p, q, &refined) || !AffineIsPlausible(refined, c.o)) break;
    h = refined;
  }
  double sum = 0;
  int matched = 0;
  std::unordered_set<int> distinct;
  for (int i = 0; i < nv; ++i) {
    sum += std::min(dist[i], c.o.beta_px);
    if (tau[i] >= 0) ++matched, distinct.insert(tau[i]);
  }
  if (matched == 0) return false;
  hit->view = view_index;
  hit->affine = h;
  hit->matched = matched;
  hit->cost = sum / nv * (double(distinct.size()) / matched);
  hit->explained.assign(distinct.begin(), distinct.end());
  std::sort(hit->explained.begin(), hit->explained.end());
  return true;
}

// The tuple being completed from one starting pair.
struct Tuple {
  std::array<Edgelet, kMaxEdgelets> t;
  std::array<int, kMaxEdgelets> idx{};
  std::array<double, kMaxDims> desc{};
  std::array<PathLibrary::Prefix, kMaxEdgelets> prefix;  // library prefix after step k
  std::vector<int> cand[kMaxEdgelets];
};

// Step k of the path from edgelet idx[k - 1] along `dir`: cone candidates nearest the path
// direction first, at most max_candidate_tries of them; a candidate is kept when the
// partial descriptor still matches a library prefix. Greedy (the paper: one constellation
// per pair, the first candidate that extends is final) or, with `backtrack`, depth first
// until one complete constellation is found.
bool Complete(Ctx& c, const PathLibrary& lib, NeighbourIndex& index, int k, double dir, Tuple* u) {
  const Path& path = lib.GetPath();
  if (k == path.n) return true;
  dir += path.theta[k - 1];
  std::vector<int>& cand = u->cand[k];
  c.budget.work += index.Cone(u->idx[k - 1], dir, c.o.eps_rad, &cand);
  const int dims = 1 + 2 * (k - 2);  // descriptor values before step k (k >= 2)
  int tries = 0;
  for (int q : cand) {
    if (!c.alive[q] || std::find(u->idx.begin(), u->idx.begin() + k, q) != u->idx.begin() + k) continue;
    if (++tries > c.o.max_candidate_tries) break;
    u->t[k] = c.test[q];
    double vals[2];
    const int nv = StepDims(u->t.data(), k, vals);
    if (!lib.Extend(u->prefix[k - 1], vals, nv, &u->prefix[k])) continue;
    u->idx[k] = q;
    u->desc[dims] = vals[0];
    if (nv > 1) u->desc[dims + 1] = vals[1];
    if (!c.o.backtrack) return Complete(c, lib, index, k + 1, dir, u);
    if (Complete(c, lib, index, k + 1, dir, u)) return true;
  }
  return false;
}

// One constellation from the pair (i, j) (Complete), then every matching library entry
// verified. Returns the best hit (cost < alpha) or false.
bool Pursue(Ctx& c, const PathLibrary& lib, int i, int j, double dir1, NeighbourIndex& index, Hit* best) {
  const int n = lib.GetPath().n;
  thread_local Tuple u;
  u.t[0] = c.test[i], u.t[1] = c.test[j];
  u.idx[0] = i, u.idx[1] = j;
  u.prefix[0] = lib.Root();
  StepDims(u.t.data(), 1, u.desc.data());
  if (!lib.Extend(u.prefix[0], u.desc.data(), 1, &u.prefix[1])) return false;
  if (!Complete(c, lib, index, 2, dir1, &u)) return false;
  const PathLibrary::Prefix& prefix = u.prefix[n - 1];
  const std::array<int, kMaxEdgelets>& idx = u.idx;
  const std::array<double, kMaxDims>& desc = u.desc;
  ++c.stats.constellations;
  std::vector<std::uint32_t> entries;
  lib.Matches(prefix, desc.data(), &entries);
  c.stats.library_matches += static_cast<long long>(entries.size());
  bool found = false;
  const int limit = std::min<int>(static_cast<int>(entries.size()), c.o.max_entries_per_match);
  if (limit < static_cast<int>(entries.size())) {
    // More matches than are verified: the nearest descriptors first (not the first views
    // stored: a rectangle's constellation matches hundreds of entries of every box-like
    // object, and the true view may come last).
    std::vector<std::pair<double, std::uint32_t>> ranked;
    ranked.reserve(entries.size());
    for (std::uint32_t i : entries) ranked.push_back({lib.Distance(lib.Entry(i).desc.data(), desc.data()), i});
    c.budget.work += static_cast<long long>(entries.size());
    std::partial_sort(ranked.begin(), ranked.begin() + limit, ranked.end());
    for (int m = 0; m < limit; ++m) entries[m] = ranked[m].second;
  }
  for (int m = 0; m < limit; ++m) {
    const LibraryEntry& e = lib.Entry(entries[m]);
    const ViewModel& view = c.views[e.view];
    std::vector<Eigen::Vector2d> p, q;
    for (int k = 0; k < n; ++k) {
      p.emplace_back(view.edgelets[e.idx[k]].x, view.edgelets[e.idx[k]].y);
      q.emplace_back(c.test[idx[k]].x, c.test[idx[k]].y);
    }
    Affine2 h;
    if (!FitAffine(p, q, &h)) continue;
    ++c.stats.verifications;
    Hit hit;
    if (!Verify(c, e.view, h, &hit)) continue;
    if (hit.cost >= c.o.alpha || hit.matched < c.o.min_matched_fraction * view.edgelets.size() ||
        hit.matched < c.o.min_matched)
      continue;
    if (!found || hit.cost < best->cost) *best = hit, found = true;
  }
  return found;
}

}  // namespace

double EdgeletDistance(const Edgelet& a, const Edgelet& b, double lambda_px_per_rad) {
  return std::hypot(a.x - b.x, a.y - b.y) + lambda_px_per_rad * OrientationDiff(a.ori, b.ori);
}

Edgelet MapEdgelet(const Affine2& h, const Edgelet& e) {
  const Eigen::Vector2d p = h.leftCols<2>() * Eigen::Vector2d(e.x, e.y) + h.col(2);
  const Eigen::Vector2d d = h.leftCols<2>() * Eigen::Vector2d(std::cos(e.ori), std::sin(e.ori));
  return {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(WrapPi(std::atan2(d.y(), d.x())))};
}

bool FitAffine(const std::vector<Eigen::Vector2d>& p, const std::vector<Eigen::Vector2d>& q, Affine2* affine) {
  if (p.size() < 3 || p.size() != q.size()) return false;
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d bx = Eigen::Vector3d::Zero(), by = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector3d r(p[i].x(), p[i].y(), 1.0);
    m += r * r.transpose();
    bx += r * q[i].x();
    by += r * q[i].y();
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(m);
  lu.setThreshold(1e-9);
  if (lu.rank() < 3) return false;
  // Collinear points: the spread across the principal direction must be real.
  const Eigen::Matrix2d cov = m.topLeftCorner<2, 2>() / m(2, 2) -
                              (m.block<2, 1>(0, 2) / m(2, 2)) * (m.block<2, 1>(0, 2) / m(2, 2)).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  if (es.eigenvalues()(0) < 1.0) return false;  // < 1 px spread across the points
  affine->row(0) = lu.solve(bx).transpose();
  affine->row(1) = lu.solve(by).transpose();
  return true;
}

bool VerifyHypothesis(const std::vector<Edgelet>& test, const std::vector<char>& alive,
                      const std::vector<ViewModel>& views, const SearchOptions& options, int view_index,
                      const Affine2& affine, Hit* hit) {
  if (test.empty()) return false;
  EdgeletGrid grid(test, options.beta_px);
  std::vector<char> a = alive;
  Budget budget;
  SearchStats stats;
  Ctx c{test, a, views, options, grid, budget, stats};
  return Verify(c, view_index, affine, hit);
}

namespace {

// explain "best": hits in order of explained test edgelets (then cost), each kept when at
// most max_claimed_fraction of its explained edgelets belong to hits already kept.
std::vector<Hit> ResolveByExplained(std::vector<Hit> hits, int n_test, double max_claimed_fraction) {
  std::stable_sort(hits.begin(), hits.end(), [](const Hit& a, const Hit& b) {
    if (a.explained.size() != b.explained.size()) return a.explained.size() > b.explained.size();
    return a.cost < b.cost;
  });
  std::vector<char> claimed(n_test, 0);
  std::vector<Hit> kept;
  for (Hit& h : hits) {
    int taken = 0;
    for (int e : h.explained) taken += claimed[e];
    if (taken > max_claimed_fraction * double(h.explained.size())) continue;
    for (int e : h.explained) claimed[e] = 1;
    kept.push_back(std::move(h));
  }
  return kept;
}

}  // namespace

std::vector<Hit> Search(const std::vector<Edgelet>& test, std::vector<char>* alive,
                        const std::vector<PathLibrary>& libraries, const std::vector<ViewModel>& views,
                        const SearchOptions& options, std::uint64_t seed, Budget* budget, SearchStats* stats) {
  std::vector<Hit> hits;
  if (test.empty()) return hits;
  EdgeletGrid grid(test, options.beta_px);
  NeighbourIndex index(test, options.min_link_px, options.max_link_px);
  Ctx c{test, *alive, views, options, grid, *budget, *stats};
  const int nt = static_cast<int>(test.size());
  // explain "first" (the paper): a detection's explained edgelets leave every further
  // search. "best": they only stop starting pairs; the hits compete at the end.
  const bool best = options.explain_best;
  std::vector<char> start = *alive;
  std::vector<char>& starts = best ? start : *alive;
  std::vector<int> order(nt), cand;
  auto finish = [&]() { return best ? ResolveByExplained(std::move(hits), nt, options.max_claimed_fraction) : hits; };
  for (int k = 0; k < static_cast<int>(libraries.size()); ++k) {
    const PathLibrary& lib = libraries[k];
    std::iota(order.begin(), order.end(), 0);
    for (int i = nt - 1; i > 0; --i)  // Fisher-Yates from hashed keys
      std::swap(order[i], order[static_cast<int>(UniformFromKey(HashKey({seed, std::uint64_t(k), std::uint64_t(i)})) * (i + 1))]);
    for (int s = 0; s < nt; ++s) {
      const int i = order[s];
      for (int side = 0; side < 2 && starts[i]; ++side) {
        const double dir1 = FirstDirection(test[i], lib.GetPath(), side);
        budget->work += index.Cone(i, dir1, options.eps_rad, &cand);
        for (int j : cand) {
          if (!starts[i]) break;
          if (!(*alive)[j] || (options.explain_pairs && !starts[j])) continue;
          if (budget->Expired()) {
            stats->stopped_at_budget = true;
            return finish();
          }
          ++stats->pairs;
          Hit hit;
          if (!Pursue(c, lib, i, j, dir1, index, &hit)) continue;
          hit.path = k;
          hit.found_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - budget->start).count();
          for (int e : hit.explained) starts[e] = 0;
          hits.push_back(std::move(hit));
        }
      }
    }
    ++stats->paths_done;
  }
  return finish();
}

}  // namespace testbed::edgelets
