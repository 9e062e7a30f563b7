#pragma once
// Counter-based random numbers: every draw is a pure function of its key, so results
// do not depend on thread count or pixel order (SENSORS.md section 0).
//
//   uint64_t key = HashKey({seed, frame, sensor, stream, pixel});
//   double u = UniformFromKey(key);                 // [0, 1)
//   double n = NormalFromKey(HashKey({..., 1}));     // N(0, 1), own Box-Muller
//
// A sequential stream for generators (scene layout, procedural textures) is
// RandomStream, a SplitMix64 counter: the same seed gives the same sequence everywhere.
// Never use std::*_distribution (implementation-defined) or std::random_device.
#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace testbed {

inline std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

inline std::uint64_t HashKey(std::initializer_list<std::uint64_t> parts) {
  std::uint64_t h = 0x6A09E667F3BCC909ull;
  for (std::uint64_t p : parts) h = SplitMix64(h ^ SplitMix64(p));
  return h;
}

// Uniform in [0, 1) from the top 53 bits.
inline double UniformFromKey(std::uint64_t key) {
  return static_cast<double>(SplitMix64(key) >> 11) * (1.0 / 9007199254740992.0);
}

// Standard normal via Box-Muller from two hashed uniforms.
inline double NormalFromKey(std::uint64_t key) {
  const double u1 = 1.0 - UniformFromKey(key);  // (0, 1]
  const double u2 = UniformFromKey(key ^ 0xD1B54A32D192ED03ull);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// Seed of scene `index` of a run with `run_seed` (so any shard can be produced alone).
inline std::uint64_t SceneSeed(std::uint64_t run_seed, std::uint64_t index) {
  return HashKey({run_seed, 0x5CE7Eull, index});
}

class RandomStream {
 public:
  explicit RandomStream(std::uint64_t seed) : state_(SplitMix64(seed)) {}
  std::uint64_t Next() { return SplitMix64(state_++); }
  double Uniform() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Integer in [lo, hi] inclusive.
  int UniformInt(int lo, int hi) {
    return lo + static_cast<int>(Next() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  double Normal() { return NormalFromKey(Next()); }

 private:
  std::uint64_t state_;
};

}  // namespace testbed
