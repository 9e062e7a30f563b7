// Paper 000's representation: the constellation descriptor's invariance (property test
// over random constellations and similarity transforms), the hash library's look-up at
// quantisation boundaries, and the parameters' one-line errors.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/random.h"
#include "detectors/detector.h"
#include "detectors/edgelets/constellation.h"
#include "detectors/edgelets/library.h"

namespace testbed::edgelets {
namespace {

double U(std::uint64_t key, double lo, double hi) { return lo + (hi - lo) * UniformFromKey(key); }

std::vector<Edgelet> RandomEdgelets(std::uint64_t seed, int n) {
  std::vector<Edgelet> e;
  for (int i = 0; i < n; ++i)
    e.push_back({static_cast<float>(U(HashKey({seed, 1, std::uint64_t(i)}), 0, 300)),
                 static_cast<float>(U(HashKey({seed, 2, std::uint64_t(i)}), 0, 300)),
                 static_cast<float>(U(HashKey({seed, 3, std::uint64_t(i)}), 0, kPi))});
  return e;
}

// Rotation by angle, scale, translation (a 2D similarity) of edgelets.
std::vector<Edgelet> Transform(const std::vector<Edgelet>& in, double angle, double scale, double tx, double ty) {
  std::vector<Edgelet> out;
  const double c = std::cos(angle), s = std::sin(angle);
  for (const Edgelet& e : in)
    out.push_back({static_cast<float>(scale * (c * e.x - s * e.y) + tx), static_cast<float>(scale * (s * e.x + c * e.y) + ty),
                   static_cast<float>(WrapPi(e.ori + angle))});
  return out;
}

double AngleDiff(double a, double b) { return std::abs(WrapSigned(a - b)); }

TEST(EdgeletsDescriptor, InvariantToRotationTranslationScale) {
  for (std::uint64_t trial = 0; trial < 200; ++trial) {
    const std::vector<Edgelet> e = RandomEdgelets(trial, 5);
    const double angle = U(HashKey({trial, 10}), -kPi, kPi), scale = U(HashKey({trial, 11}), 0.3, 3.0);
    const std::vector<Edgelet> t = Transform(e, angle, scale, U(HashKey({trial, 12}), -500, 500), U(HashKey({trial, 13}), -500, 500));
    const int idx[5] = {0, 1, 2, 3, 4};
    double a[kMaxDims], b[kMaxDims];
    ASSERT_EQ(Descriptor(e, idx, 5, a), 7);
    ASSERT_EQ(Descriptor(t, idx, 5, b), 7);
    for (int d = 0; d < 7; ++d) {
      if (DimIsAngle(d)) {
        EXPECT_LT(OrientationDiff(a[d], b[d]), 1e-4) << "trial " << trial << " dim " << d;
      } else {
        EXPECT_NEAR(a[d], b[d], 1e-4) << "trial " << trial << " dim " << d;
      }
    }
    // The path (base angle mod pi, turns) is invariant too.
    auto path = [](const std::vector<Edgelet>& x, double* th) {
      double dir[4];
      for (int i = 0; i < 4; ++i) dir[i] = std::atan2(x[i + 1].y - x[i].y, x[i + 1].x - x[i].x);
      th[0] = WrapPi(dir[0] - x[0].ori);
      for (int i = 1; i < 4; ++i) th[i] = WrapSigned(dir[i] - dir[i - 1]);
    };
    double pa[4], pb[4];
    path(e, pa);
    path(t, pb);
    EXPECT_LT(OrientationDiff(pa[0], pb[0]), 1e-4);
    for (int i = 1; i < 4; ++i) EXPECT_LT(AngleDiff(pa[i], pb[i]), 1e-4);
  }
}

TEST(EdgeletsDescriptor, ChangesWhenTheShapeChanges) {
  // Not trivially constant: moving one edgelet changes the descriptor.
  std::vector<Edgelet> e = RandomEdgelets(7, 5);
  const int idx[5] = {0, 1, 2, 3, 4};
  double a[kMaxDims], b[kMaxDims];
  Descriptor(e, idx, 5, a);
  e[2].x += 40;
  e[3].ori = static_cast<float>(WrapPi(e[3].ori + 0.5));
  Descriptor(e, idx, 5, b);
  double diff = 0;
  for (int d = 0; d < 7; ++d) diff += std::abs(a[d] - b[d]);
  EXPECT_GT(diff, 0.1);
}

TEST(EdgeletsLibrary, LookupFindsEveryStoredConstellationWithinTolerance) {
  Path p;
  p.n = 5;
  const DescriptorTolerance tol{0.02 * 2 * kPi, 0.2};
  PathLibrary lib(p, tol);
  const int n_entries = 3000;
  std::vector<std::array<double, 7>> stored(n_entries);
  for (int i = 0; i < n_entries; ++i) {
    for (int d = 0; d < 7; ++d) {
      // Half the values sit exactly on or next to cell boundaries.
      const std::uint64_t k = HashKey({99, std::uint64_t(i), std::uint64_t(d)});
      double v = DimIsAngle(d) ? U(k, 0, kPi) : U(k, -2, 2);
      if (i % 2 == 0) {
        const double w = DimIsAngle(d) ? kPi / std::floor(kPi / (2 * tol.phi_rad)) : 2 * tol.delta;
        v = std::round(v / w) * w + (i % 4 == 0 ? 1e-9 : -1e-9);
        if (DimIsAngle(d)) v = WrapPi(v);
      }
      stored[i][d] = v;
    }
    const int idx[5] = {i % 7, 1, 2, 3, 4};
    lib.Add(i, idx, stored[i].data());
  }
  int misses = 0, found_outside = 0;
  for (int i = 0; i < n_entries; ++i) {
    for (int q = 0; q < 4; ++q) {
      // A query displaced by up to 0.98 of the tolerance in every dimension.
      std::array<double, 7> query;
      for (int d = 0; d < 7; ++d) {
        const double t = DimIsAngle(d) ? tol.phi_rad : tol.delta;
        const double s = U(HashKey({5, std::uint64_t(i), std::uint64_t(q), std::uint64_t(d)}), -0.98, 0.98);
        query[d] = stored[i][d] + s * t;
        if (DimIsAngle(d)) query[d] = WrapPi(query[d]);
      }
      PathLibrary::Prefix prefix = lib.Root(), next;
      bool alive = true;
      for (int d = 0; d < 7 && alive;) {
        const int step = d == 0 ? 1 : 2;
        alive = lib.Extend(prefix, query.data() + d, step, &next);
        prefix = next;
        d += step;
      }
      ASSERT_TRUE(alive) << "entry " << i << " pruned";
      std::vector<std::uint32_t> hits;
      lib.Matches(prefix, query.data(), &hits);
      bool self = false;
      for (std::uint32_t h : hits) {
        self |= lib.Entry(h).view == i;
        float f[7];
        for (int d = 0; d < 7; ++d) f[d] = lib.Entry(h).desc[d];
        found_outside += !lib.WithinTolerance(f, query.data());
      }
      misses += !self;
    }
  }
  EXPECT_EQ(misses, 0);
  EXPECT_EQ(found_outside, 0);
  // Far queries find nothing.
  std::array<double, 7> far = stored[1];
  far[2] += 1.0;  // delta beyond tolerance
  PathLibrary::Prefix prefix = lib.Root(), next;
  std::vector<std::uint32_t> hits;
  bool alive = true;
  for (int d = 0; d < 7 && alive;) {
    const int step = d == 0 ? 1 : 2;
    alive = lib.Extend(prefix, far.data() + d, step, &next);
    prefix = next;
    d += step;
  }
  if (alive) lib.Matches(prefix, far.data(), &hits);
  for (std::uint32_t h : hits) EXPECT_NE(lib.Entry(h).view, 1);
}

TEST(EdgeletsExtraction, MinContrastDropsFaintSegmentsAndKeepsStrongOnes) {
  // Two vertical steps on a 160 x 120 grey image: 60 grey levels at x = 40, 12 at x = 120.
  cv::Mat gray(120, 160, CV_8U, cv::Scalar(100));
  gray.colRange(40, 80).setTo(160);
  gray.colRange(120, 160).setTo(112);
  EXPECT_NEAR(SegmentContrast(gray, 40, 20, 40, 100, 8, 2), 60, 1e-9);
  EXPECT_NEAR(SegmentContrast(gray, 120, 20, 120, 100, 8, 2), 12, 1e-9);
  auto columns = [&](double min_contrast) {
    EdgeletOptions o;
    o.min_contrast = min_contrast;
    int near40 = 0, near120 = 0;
    for (const Edgelet& e : ExtractEdgelets(gray, o)) {
      near40 += std::abs(e.x - 40) < 3;
      near120 += std::abs(e.x - 120) < 3;
    }
    return std::make_pair(near40, near120);
  };
  const auto all = columns(0), strong = columns(30);
  EXPECT_GT(all.first, 3);
  EXPECT_GT(all.second, 3);
  EXPECT_EQ(strong.first, all.first);  // 60 >= 30: kept
  EXPECT_EQ(strong.second, 0);         // 12 < 30: dropped
}

TEST(EdgeletsParams, BadValuesAreOneLineErrorsNamingTheKey) {
  auto message = [](const std::string& json) {
    try {
      MakeDetector("edgelets", json);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string a = message(R"({"epsilon": -1})");
  EXPECT_NE(a.find("'epsilon'"), std::string::npos) << a;
  const std::string b = message(R"({"budget_clock": "sundial"})");
  EXPECT_NE(b.find("'budget_clock'"), std::string::npos) << b;
  const std::string c = message(R"({"min_link_px": 300, "max_link_px": 100})");
  EXPECT_NE(c.find("'max_link_px'"), std::string::npos) << c;
  const std::string d = message(R"({"paths": 7, "random_paths": 5})");
  EXPECT_NE(d.find("'paths'"), std::string::npos) << d;
  const std::string f = message(R"({"min_contrast": 300})");
  EXPECT_NE(f.find("'min_contrast'"), std::string::npos) << f;
  const std::string e = message(R"({"no_such_key": 1})");
  EXPECT_NE(e.find("no_such_key"), std::string::npos) << e;
  for (const std::string& m : {a, b, c, d, e, f}) EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_EQ(message("{}"), "");
}

}  // namespace
}  // namespace testbed::edgelets
