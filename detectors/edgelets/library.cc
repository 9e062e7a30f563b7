#include "detectors/edgelets/library.h"

#include <algorithm>
#include <cmath>

#include "core/random.h"

namespace testbed::edgelets {

PathLibrary::PathLibrary(const Path& path, const DescriptorTolerance& tol) : path_(path), tol_(tol) {
  phi_cells_ = std::max(1, static_cast<int>(std::floor(kPi / (2 * tol.phi_rad))));
  phi_width_ = kPi / phi_cells_;
  delta_width_ = 2 * tol.delta;
  prefixes_.resize(Dims() + 1);
}

std::uint64_t PathLibrary::Chain(std::uint64_t key, long long cell) {
  return SplitMix64(key ^ SplitMix64(static_cast<std::uint64_t>(cell) + 0x51ED27ull));
}

long long PathLibrary::Cell(int dim, double v) const {
  if (DimIsAngle(dim)) {
    long long c = static_cast<long long>(std::floor(WrapPi(v) / phi_width_));
    return std::min<long long>(c, phi_cells_ - 1);
  }
  return static_cast<long long>(std::floor(v / delta_width_));
}

int PathLibrary::CandidateCells(int dim, double v, long long* cells) const {
  if (DimIsAngle(dim)) {
    if (phi_cells_ == 1) {
      cells[0] = 0;
      return 1;
    }
    v = WrapPi(v);
    const long long c = Cell(dim, v);
    cells[0] = c;
    const double lo = c * phi_width_, hi = (c + 1) * phi_width_;
    if (v - tol_.phi_rad < lo) {
      cells[1] = (c + phi_cells_ - 1) % phi_cells_;
      return 2;
    }
    if (v + tol_.phi_rad >= hi) {
      cells[1] = (c + 1) % phi_cells_;
      return 2;
    }
    return 1;
  }
  const long long c = Cell(dim, v);
  cells[0] = c;
  if (v - tol_.delta < c * delta_width_) {
    cells[1] = c - 1;
    return 2;
  }
  if (v + tol_.delta >= (c + 1) * delta_width_) {
    cells[1] = c + 1;
    return 2;
  }
  return 1;
}

void PathLibrary::Add(int view, const int* idx, const double* desc) {
  LibraryEntry e;
  e.view = view;
  for (int i = 0; i < path_.n; ++i) e.idx[i] = static_cast<std::uint16_t>(idx[i]);
  std::uint64_t key = kRootKey;
  const int dims = Dims();
  for (int d = 0; d < dims; ++d) {
    e.desc[d] = static_cast<float>(desc[d]);
    key = Chain(key, Cell(d, desc[d]));
    prefixes_[d + 1].insert(key);
  }
  full_[key].push_back(static_cast<std::uint32_t>(entries_.size()));
  entries_.push_back(e);
}

bool PathLibrary::Extend(const Prefix& in, const double* vals, int n, Prefix* out) const {
  out->keys.clear();
  out->dims = in.dims + n;
  long long c0[2], c1[2];
  const int n0 = CandidateCells(in.dims, vals[0], c0);
  const int n1 = n > 1 ? CandidateCells(in.dims + 1, vals[1], c1) : 1;
  const auto& set_mid = prefixes_[in.dims + 1];
  const auto& set_end = prefixes_[out->dims];
  for (std::uint64_t k : in.keys) {
    for (int a = 0; a < n0; ++a) {
      const std::uint64_t ka = Chain(k, c0[a]);
      if (!set_mid.count(ka)) continue;
      if (n == 1) {
        out->keys.push_back(ka);
        continue;
      }
      for (int b = 0; b < n1; ++b) {
        const std::uint64_t kb = Chain(ka, c1[b]);
        if (set_end.count(kb)) out->keys.push_back(kb);
      }
    }
  }
  return !out->keys.empty();
}

bool PathLibrary::WithinTolerance(const float* stored, const double* desc) const {
  for (int d = 0; d < Dims(); ++d) {
    if (DimIsAngle(d)) {
      if (OrientationDiff(stored[d], desc[d]) >= tol_.phi_rad) return false;
    } else if (std::abs(stored[d] - desc[d]) >= tol_.delta) {
      return false;
    }
  }
  return true;
}

double PathLibrary::Distance(const float* stored, const double* desc) const {
  double sum = 0;
  for (int d = 0; d < Dims(); ++d) {
    const double r = DimIsAngle(d) ? OrientationDiff(stored[d], desc[d]) / tol_.phi_rad : (stored[d] - desc[d]) / tol_.delta;
    sum += r * r;
  }
  return sum;
}

void PathLibrary::Matches(const Prefix& full, const double* desc, std::vector<std::uint32_t>* out) const {
  out->clear();
  for (std::uint64_t k : full.keys) {
    auto it = full_.find(k);
    if (it == full_.end()) continue;
    for (std::uint32_t i : it->second)
      if (WithinTolerance(entries_[i].desc.data(), desc)) out->push_back(i);
  }
  std::sort(out->begin(), out->end());
}

}  // namespace testbed::edgelets
