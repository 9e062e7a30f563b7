// Pure logic of `testbed sweep` (see sweep.h).
#include "eval/sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <stdexcept>

namespace testbed {
namespace {

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// Strict number: the whole text must parse, finite.
bool ParseNumber(const std::string& text, double* out) {
  const std::string t = Trim(text);
  if (t.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

double Round12(double v) {
  if (v == 0) return 0;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.12g", v);
  return std::strtod(buf, nullptr);
}

// splitmix64: a fixed, portable generator (std distributions differ between libraries).
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n) without modulo bias worth speaking of (n << 2^64): multiply-high.
  std::size_t Below(std::size_t n) {
    return static_cast<std::size_t>((static_cast<unsigned __int128>(Next()) * n) >> 64);
  }
};

// Linear-interpolated quantile of sorted values, q in [0, 1].
double Quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0;
  const double pos = q * (sorted.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(pos));
  if (i + 1 >= sorted.size()) return sorted.back();
  const double f = pos - i;
  return sorted[i] + f * (sorted[i + 1] - sorted[i]);
}

bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

}  // namespace

SweepAxis ParseVary(const std::string& arg) {
  auto fail = [&](const std::string& why) -> SweepAxis {
    throw std::invalid_argument("--vary '" + arg + "': " + why);
  };
  const auto eq = arg.find('=');
  if (eq == std::string::npos) return fail("expected KEY=a:b:step or KEY=v1,v2,...");
  SweepAxis axis;
  axis.key = Trim(arg.substr(0, eq));
  axis.spec = Trim(arg.substr(eq + 1));
  if (axis.key.empty()) return fail("empty KEY");
  if (axis.spec.empty()) return fail("no values after '='");
  if (axis.spec.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (true) {
      const auto c = axis.spec.find(':', start);
      parts.push_back(axis.spec.substr(start, c == std::string::npos ? std::string::npos : c - start));
      if (c == std::string::npos) break;
      start = c + 1;
    }
    double a = 0, b = 0, step = 0;
    if (parts.size() != 3 || !ParseNumber(parts[0], &a) || !ParseNumber(parts[1], &b) ||
        !ParseNumber(parts[2], &step)) {
      return fail("expected a:b:step with three numbers");
    }
    if (step == 0) return fail("step must not be 0");
    if ((b - a) * step < 0) return fail("step goes away from b (a:b:step needs sign(step) = sign(b - a))");
    const double n = std::floor((b - a) / step + 1e-9) + 1;
    if (n > kMaxAxisValues) return fail("more than " + std::to_string(kMaxAxisValues) + " values");
    for (int i = 0; i < static_cast<int>(n); ++i) axis.values.push_back(Round12(a + i * step));
  } else {
    std::size_t start = 0;
    while (true) {
      const auto c = axis.spec.find(',', start);
      const std::string item = axis.spec.substr(start, c == std::string::npos ? std::string::npos : c - start);
      double v = 0;
      if (!ParseNumber(item, &v)) return fail("'" + Trim(item) + "' is not a number");
      axis.values.push_back(v);
      if (static_cast<int>(axis.values.size()) > kMaxAxisValues) {
        return fail("more than " + std::to_string(kMaxAxisValues) + " values");
      }
      if (c == std::string::npos) break;
      start = c + 1;
    }
  }
  return axis;
}

std::vector<GridPoint> ExpandGrid(const std::vector<SweepAxis>& axes) {
  if (axes.empty()) throw std::invalid_argument("--vary: at least one is needed");
  std::set<std::string> keys;
  double total = 1;
  for (const SweepAxis& a : axes) {
    if (a.values.empty()) throw std::invalid_argument("--vary " + a.key + ": no values");
    if (!keys.insert(a.key).second) throw std::invalid_argument("--vary " + a.key + ": given twice");
    total *= static_cast<double>(a.values.size());
  }
  if (total > 1e6) throw std::invalid_argument("--vary: the grid has more than 1e6 points");
  std::vector<GridPoint> grid;
  std::vector<std::size_t> idx(axes.size(), 0);
  for (int i = 0; i < static_cast<int>(total); ++i) {
    GridPoint p;
    p.index = i;
    for (std::size_t k = 0; k < axes.size(); ++k) p.values.push_back(axes[k].values[idx[k]]);
    grid.push_back(p);
    for (std::size_t k = axes.size(); k-- > 0;) {
      if (++idx[k] < axes[k].values.size()) break;
      idx[k] = 0;
    }
  }
  return grid;
}

std::string KnobValueText(double v) {
  char buf[64];
  if (std::floor(v) == v && std::fabs(v) < 1e15) {
    std::snprintf(buf, sizeof(buf), "%lld", static_cast<long long>(v));
  } else {
    std::snprintf(buf, sizeof(buf), "%.6g", v);
  }
  return buf;
}

bool BreakRule::Breaks(double value) const {
  switch (op) {
    case Op::kLess: return value < level;
    case Op::kLessEqual: return value <= level;
    case Op::kGreater: return value > level;
    case Op::kGreaterEqual: return value >= level;
  }
  return false;
}

BreakRule ParseBreakRule(const std::string& arg) {
  BreakRule r;
  r.text = arg;
  const auto pos = arg.find_first_of("<>");
  if (pos == std::string::npos) {
    throw std::invalid_argument("--break '" + arg + "': expected SCORE<LEVEL (or <=, >, >=), e.g. recall<0.5");
  }
  r.score = Trim(arg.substr(0, pos));
  std::size_t level_at = pos + 1;
  const bool eq = level_at < arg.size() && arg[level_at] == '=';
  if (eq) ++level_at;
  r.op = arg[pos] == '<' ? (eq ? BreakRule::Op::kLessEqual : BreakRule::Op::kLess)
                         : (eq ? BreakRule::Op::kGreaterEqual : BreakRule::Op::kGreater);
  if (r.score.empty()) throw std::invalid_argument("--break '" + arg + "': no score name before the comparison");
  if (!ParseNumber(arg.substr(level_at), &r.level)) {
    throw std::invalid_argument("--break '" + arg + "': the level after the comparison is not a number");
  }
  return r;
}

BreakingPoint FindBreakingPoint(const std::vector<double>& x, const std::vector<std::optional<double>>& y,
                                const BreakRule& rule) {
  if (x.size() != y.size()) throw std::invalid_argument("FindBreakingPoint: x and y differ in size");
  BreakingPoint bp;
  int prev = -1;  // last point with a score that did not break
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!y[i]) continue;
    if (!rule.Breaks(*y[i])) {
      prev = static_cast<int>(i);
      continue;
    }
    bp.found = true;
    bp.first_broken = static_cast<int>(i);
    if (prev < 0) {
      bp.at_first_point = true;
      bp.knob = x[i];
      return bp;
    }
    const double y0 = *y[prev], y1 = *y[i];
    const double x0 = x[prev], x1 = x[i];
    // y0 does not break and y1 does, so the level lies in [y0, y1] (or y1 == y0 == level
    // for <= / >=, where the first broken point is the answer).
    if (y1 == y0) {
      bp.knob = x1;
    } else {
      const double f = std::clamp((rule.level - y0) / (y1 - y0), 0.0, 1.0);
      bp.knob = x0 + f * (x1 - x0);
      bp.interpolated = true;
    }
    return bp;
  }
  return bp;
}

bool BootstrapOptions::IsValid(std::string* error) const {
  if (resamples < 1 || resamples > 1000000) {
    if (error) *error = "BootstrapOptions.resamples = " + std::to_string(resamples) + ": must be in [1, 1e6]";
    return false;
  }
  if (!(confidence > 0 && confidence < 1)) {
    if (error) *error = "BootstrapOptions.confidence = " + std::to_string(confidence) + ": must be in (0, 1)";
    return false;
  }
  return true;
}

Interval BootstrapRatioCi(const std::vector<std::pair<double, double>>& units, const BootstrapOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw std::invalid_argument(err);
  Interval out;
  double num = 0, den = 0;
  for (const auto& [n, d] : units) {
    if (n < 0 || d < 0 || !std::isfinite(n) || !std::isfinite(d)) {
      throw std::invalid_argument("BootstrapRatioCi: counts must be finite and >= 0");
    }
    num += n;
    den += d;
    out.units += d > 0;
  }
  if (den <= 0) return out;
  out.estimate = num / den;
  SplitMix64 rng{options.seed};
  std::vector<double> stats;
  stats.reserve(options.resamples);
  const std::size_t n = units.size();
  for (int r = 0; r < options.resamples; ++r) {
    double sn = 0, sd = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const auto& u = units[rng.Below(n)];
      sn += u.first;
      sd += u.second;
    }
    if (sd > 0) stats.push_back(sn / sd);
  }
  std::sort(stats.begin(), stats.end());
  const double alpha = 1 - options.confidence;
  out.lo = Quantile(stats, alpha / 2);
  out.hi = Quantile(stats, 1 - alpha / 2);
  return out;
}

std::string MeasuredStatOfKnob(const std::string& key) {
  struct Map {
    const char* prefix;
    const char* stat;
  };
  static const Map kMap[] = {
      {"scene.num_objects", "targets_mean"},
      {"scene.num_distractors", "distractors_mean"},
      {"scene.visib_fract", "visib_fract_mean"},
      {"scene.camera.distance", "camera_distance_mean"},
      {"scene.camera.elevation_deg", "camera_elevation_deg_mean"},
  };
  for (const Map& m : kMap) {
    const std::string p = m.prefix;
    if (key == p || StartsWith(key, p + ".")) return m.stat;
  }
  return "";
}

}  // namespace testbed
