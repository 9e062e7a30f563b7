// Keyed random draws of the sensor models (sim/sensor_random.h): the ziggurat normal
// follows N(0, 1) (moments, CDF at many points, the tail beyond the ziggurat's base
// strip) over several seeds, stays within its documented bound, and KeyStream equals
// HashKey bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/random.h"
#include "sim/sensor_random.h"

namespace testbed {
namespace {

using sensor_internal::KeyStream;
using sensor_internal::kZigguratMaxAbs;
using sensor_internal::ZigguratNormal;

double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(SensorRandom, ZigguratIsStandardNormal) {
  const std::vector<double> cuts = {-3.9, -3.0, -2.5, -2.0, -1.5, -1.0, -0.5, -0.2, 0.0,
                                    0.3,  0.7,  1.2,  1.8,  2.2,  2.8,  3.3,  3.66, 4.0};
  for (std::uint64_t seed : {1ull, 77ull, 123456789ull}) {
    const KeyStream ks(HashKey({seed, 0x5EEDull}));
    const int n = 2000000;
    double sum = 0, sum2 = 0, sum4 = 0, max_abs = 0;
    std::vector<long> below(cuts.size(), 0);
    long tail = 0;
    for (int i = 0; i < n; ++i) {
      const double x = ZigguratNormal(ks.Pixel(static_cast<std::uint64_t>(i)));
      sum += x;
      sum2 += x * x;
      sum4 += x * x * x * x;
      max_abs = std::max(max_abs, std::fabs(x));
      if (std::fabs(x) > sensor_internal::ziggurat::kR) ++tail;
      for (std::size_t c = 0; c < cuts.size(); ++c) below[c] += x < cuts[c];
    }
    const double mean = sum / n, var = sum2 / n - mean * mean, kurt = sum4 / n;
    EXPECT_LT(std::fabs(mean), 5.0 / std::sqrt(n)) << seed;
    EXPECT_NEAR(var, 1.0, 5.0 * std::sqrt(2.0 / n)) << seed;
    EXPECT_NEAR(kurt, 3.0, 5.0 * std::sqrt(96.0 / n)) << seed;  // E x^4 = 3, var 96
    EXPECT_LE(max_abs, kZigguratMaxAbs);
    for (std::size_t c = 0; c < cuts.size(); ++c) {
      const double p = Phi(cuts[c]);
      const double se = std::sqrt(p * (1 - p) / n);
      EXPECT_NEAR(static_cast<double>(below[c]) / n, p, 5 * se + 1e-7)
          << "seed " << seed << " P(x < " << cuts[c] << ")";
    }
    const double p_tail = 2 * (1 - Phi(sensor_internal::ziggurat::kR));
    EXPECT_NEAR(static_cast<double>(tail) / n, p_tail, 5 * std::sqrt(p_tail / n)) << seed;
    EXPECT_GT(tail, 0);
  }
}

TEST(SensorRandom, KeyStreamEqualsHashKeyAndDrawsArePure) {
  for (std::uint64_t prefix : {0ull, 5ull, 0xFFFFFFFFFFFFFFFFull}) {
    const KeyStream ks(prefix);
    for (std::uint64_t pix : {0ull, 1ull, 307199ull, 1ull << 40}) {
      EXPECT_EQ(ks.Pixel(pix), HashKey({prefix, pix}));
      for (std::uint64_t sub : {0ull, 1ull, 3ull}) {
        EXPECT_EQ(ks.Key(pix, sub), HashKey({prefix, pix, sub}));
      }
      EXPECT_EQ(ZigguratNormal(ks.Pixel(pix)), ZigguratNormal(HashKey({prefix, pix})));
    }
  }
  // Neighbouring keys are not correlated (lag-1 correlation of consecutive pixels).
  const KeyStream ks(HashKey({9, 9}));
  double sxy = 0, sxx = 0;
  double prev = ZigguratNormal(ks.Pixel(0));
  const int n = 500000;
  for (int i = 1; i <= n; ++i) {
    const double x = ZigguratNormal(ks.Pixel(static_cast<std::uint64_t>(i)));
    sxy += x * prev;
    sxx += x * x;
    prev = x;
  }
  EXPECT_LT(std::fabs(sxy / sxx), 5.0 / std::sqrt(n));
}

}  // namespace
}  // namespace testbed
