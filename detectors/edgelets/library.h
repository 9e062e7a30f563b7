#pragma once
// One quantised hash library per fixed path (paper 000, III-C): key = the quantised
// descriptor f^Theta = (Phi, Delta) of a constellation, value = (view, edgelet tuple),
// shared by all objects and views.
//
// Cells are at least twice the tolerance wide, so a value's matches lie in its own cell
// or in one neighbour; a look-up tries both in every dimension (at most 2 per dimension,
// pruned level by level), so no stored constellation within tolerance is ever missed at a
// quantisation boundary. Prefix sets (one per step of the incremental descriptor) let the
// search stop as soon as no stored prefix can match.
//
//   PathLibrary lib(path, {phi_tol_rad, delta_tol});
//   lib.Add(view, idx, desc);
//   PathLibrary::Prefix p = lib.Root(), q;
//   if (lib.Extend(p, vals, 1, &q)) ...        // step by step
//   lib.Matches(full_prefix, desc, &entries);  // exact tolerance check
#include <array>
#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "detectors/edgelets/constellation.h"

namespace testbed::edgelets {

struct DescriptorTolerance {
  double phi_rad = 0.02 * 2 * kPi;  // |phi_v - phi_t| (mod pi)
  double delta = 0.2;               // |ln delta_v - ln delta_t|
};

struct LibraryEntry {
  int view = 0;                               // global view index
  std::array<std::uint16_t, kMaxEdgelets> idx{};  // the view's edgelets
  std::array<float, kMaxDims> desc{};
};

class PathLibrary {
 public:
  PathLibrary(const Path& path, const DescriptorTolerance& tol);
  const Path& GetPath() const { return path_; }
  const DescriptorTolerance& Tolerance() const { return tol_; }
  int Dims() const { return 2 * path_.n - 3; }
  std::size_t Size() const { return entries_.size(); }
  const LibraryEntry& Entry(std::uint32_t i) const { return entries_[i]; }

  void Add(int view, const int* idx, const double* desc);

  struct Prefix {
    std::vector<std::uint64_t> keys;
    int dims = 0;
  };
  Prefix Root() const { return {{kRootKey}, 0}; }
  // Appends `n` values (one step: 1 or 2) to every key of `in`; false when no stored
  // prefix matches any of them.
  bool Extend(const Prefix& in, const double* vals, int n, Prefix* out) const;
  // Entries in the cells of a complete prefix whose descriptor is within tolerance.
  void Matches(const Prefix& full, const double* desc, std::vector<std::uint32_t>* out) const;
  // Sum over dimensions of the squared difference in units of the tolerance (0: equal).
  double Distance(const float* stored, const double* desc) const;
  // Within tolerance in every dimension.
  bool WithinTolerance(const float* stored, const double* desc) const;

 private:
  static constexpr std::uint64_t kRootKey = 0x9E3779B97F4A7C15ull;
  long long Cell(int dim, double v) const;
  // The one or two cells whose values can lie within tolerance of v.
  int CandidateCells(int dim, double v, long long* cells) const;
  static std::uint64_t Chain(std::uint64_t key, long long cell);

  Path path_;
  DescriptorTolerance tol_;
  int phi_cells_ = 1;
  double phi_width_ = kPi, delta_width_ = 0.4;
  std::vector<LibraryEntry> entries_;
  std::vector<std::unordered_set<std::uint64_t>> prefixes_;  // by dims count
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> full_;
};

}  // namespace testbed::edgelets
