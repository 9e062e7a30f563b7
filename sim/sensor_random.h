#pragma once
// Fast keyed random draws for the sensor models (SENSORS.md section 0): a draw is a pure
// function of its 64-bit key, so results do not depend on thread count or pixel order.
//
//   KeyStream ks(prefix);                      // prefix = HashKey({seed, frame, sensor, stream})
//   double n = ZigguratNormal(ks.Key(pixel));  // N(0, 1)
//   double u = ZigguratUniform(ks.Key(pixel)); // [0, 1)
//
// ZigguratNormal is the ziggurat method of Marsaglia & Tsang (2000, J. Stat. Softw. 5(8))
// in Doornik's form (2005, "An improved ziggurat method to generate normal random
// samples"), 256 layers, driven by the bits of the key itself: 8 bits pick the layer and
// 53 bits the abscissa. It is exact (not an approximation of the normal law); about 99 %
// of draws take the fast path (one table look-up and a multiply), the rest re-draw from
// SplitMix64 successors of the key (still a pure function of the key). It replaces
// Box-Muller (models/random.h NormalFromKey: two hashes, log, sqrt, cos) in the per-pixel
// loops of the sensor models, where that was most of the cost.
#include <array>
#include <cmath>
#include <cstdint>

#include "core/random.h"

namespace testbed {
namespace sensor_internal {

// CaptureContext::Key(prefix, pixel, sub) with the pixel-independent part hashed once:
// HashKey({a, b, c}) = M(M(M(h0 ^ M(a)) ^ M(b)) ^ M(c)), M = SplitMix64, so
// Key(pixel, sub) == HashKey({prefix, pixel, sub}) bit for bit, and
// Key2(pixel) == HashKey({prefix, pixel}).
class KeyStream {
 public:
  explicit KeyStream(std::uint64_t prefix)
      : h1_(SplitMix64(0x6A09E667F3BCC909ull ^ SplitMix64(prefix))) {}
  // The part shared by every sub-draw of one pixel (== HashKey({prefix, pixel})).
  std::uint64_t Pixel(std::uint64_t pixel) const { return SplitMix64(h1_ ^ SplitMix64(pixel)); }
  static std::uint64_t Sub(std::uint64_t pixel_part, std::uint64_t sub) {
    return SplitMix64(pixel_part ^ SplitMix64(sub));
  }
  std::uint64_t Key(std::uint64_t pixel, std::uint64_t sub = 0) const {
    return Sub(Pixel(pixel), sub);
  }

 private:
  std::uint64_t h1_;
};

namespace ziggurat {
constexpr int kLayers = 256;
constexpr double kR = 3.6541528853610088;      // start of the tail
constexpr double kV = 0.00492867323399;        // area of every layer
struct Tables {
  std::array<double, kLayers + 1> x{};   // layer edges, x[0] = kV / f(kR), x[1] = kR, x[256] = 0
  std::array<double, kLayers> ratio{};   // x[i + 1] / x[i]
  Tables() {
    const auto f = [](double t) { return std::exp(-0.5 * t * t); };
    x[0] = kV / f(kR);
    x[1] = kR;
    for (int i = 2; i < kLayers; ++i) x[i] = std::sqrt(-2.0 * std::log(kV / x[i - 1] + f(x[i - 1])));
    x[kLayers] = 0.0;
    for (int i = 0; i < kLayers; ++i) ratio[i] = x[i + 1] / x[i];
  }
};
inline const Tables& Get() {
  static const Tables t;
  return t;
}
// 53-bit uniforms from a 64-bit word.
inline double U53(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}
}  // namespace ziggurat

// |ZigguratNormal(k)| never exceeds this: the tail returns kR + E / kR with
// E = -ln(U), U >= 2^-53, so E <= 53 ln 2 (used to bound how far a keyed shift can move).
constexpr double kZigguratMaxAbs = ziggurat::kR + 36.7368005696771 / ziggurat::kR;

// N(0, 1) from the key's bits (see the header comment).
inline double ZigguratNormal(std::uint64_t key) {
  using namespace ziggurat;
  const Tables& t = Get();
  std::uint64_t bits = key;
  std::uint64_t next = key;
  for (;;) {
    const int i = static_cast<int>(bits & 0xFF);
    const double u = 2.0 * U53(bits) - 1.0;  // [-1, 1)
    if (std::fabs(u) < t.ratio[i]) return u * t.x[i];
    next = SplitMix64(next);
    if (i == 0) {  // the tail beyond kR (Marsaglia 1964)
      for (;;) {
        const double e = -std::log(1.0 - U53(next)) / kR;  // 1 - U in (0, 1]
        next = SplitMix64(next);
        const double y = -std::log(1.0 - U53(next));
        next = SplitMix64(next);
        if (y + y >= e * e) return u < 0 ? -(kR + e) : kR + e;
      }
    }
    const double xx = u * t.x[i];
    const double f0 = std::exp(-0.5 * (t.x[i] * t.x[i] - xx * xx));
    const double f1 = std::exp(-0.5 * (t.x[i + 1] * t.x[i + 1] - xx * xx));
    if (f1 + U53(next) * (f0 - f1) < 1.0) return xx;
    next = SplitMix64(next);
    bits = next;
  }
}

// Uniform in [0, 1) from the key's top 53 bits (the key is already a SplitMix64 output).
inline double KeyUniform(std::uint64_t key) { return ziggurat::U53(key); }

}  // namespace sensor_internal
}  // namespace testbed
