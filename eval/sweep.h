#pragma once
// Pure logic of `testbed sweep` (tools/cmd_sweep.cc): the --vary grid, the --break rule,
// the breaking point along a curve and per-scene bootstrap confidence intervals. No I/O,
// no randomness beyond the seeded generator below, so every function is a pure function
// of its arguments.
//
//   SweepAxis a = ParseVary("detector.trans_noise_m=0:0.03:0.005");  // 0, 0.005, ..., 0.03
//   SweepAxis b = ParseVary("scene.num_distractors=0,2,4");          // a list
//   std::vector<GridPoint> grid = ExpandGrid({a, b});                // 7 x 3, b fastest
//   BreakRule rule = ParseBreakRule("recall<0.5");
//   BreakingPoint bp = FindBreakingPoint(knob_values, recalls, rule);
//   Interval ci = BootstrapRatioCi({{correct, gts}, ...}, {});      // per-scene counts
//
// Breaking point semantics (FindBreakingPoint): along the curve in the order given (the
// --vary order, a to b), the first grid point whose score meets the rule ("falls below
// the level") is found. When it is the first point, the breaking point is that knob value
// (the detector is broken from the start; `at_first_point` says so). Otherwise the knob
// value is interpolated linearly between the last point that did not break and the first
// that did, at the score equal to the level (`interpolated`). A curve that never breaks
// has `found` false.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace testbed {

// One --vary: a knob key and its values in the order they are swept.
struct SweepAxis {
  std::string key;
  std::vector<double> values;
  std::string spec;  // the text after '=' as given
};

// "KEY=a:b:step" (a, a + step, ... while not past b; step may be negative when b < a) or
// "KEY=v1,v2,..." (a list, duplicates allowed). Values a + i * step are rounded to 12
// significant digits (0.1 * 3 is 0.3). At most kMaxAxisValues values. Throws
// std::invalid_argument "--vary 'ARG': CONSTRAINT". The key is not checked here.
inline constexpr int kMaxAxisValues = 10000;
SweepAxis ParseVary(const std::string& arg);

struct GridPoint {
  int index = 0;               // row-major position in the grid (last axis fastest)
  std::vector<double> values;  // one per axis
};
// The Cartesian product of the axes, row-major (the first axis slowest). Throws
// std::invalid_argument when there are no axes, an axis is empty, the same key is
// varied twice, or the grid has more than 1e6 points.
std::vector<GridPoint> ExpandGrid(const std::vector<SweepAxis>& axes);

// Short text of a knob value for folder names and tables: integers without a fraction,
// others with up to 6 significant digits ("0.005", "3", "1e-05").
std::string KnobValueText(double v);

// --break SCORE<LEVEL, SCORE<=LEVEL, SCORE>LEVEL or SCORE>=LEVEL ("recall<0.5",
// "time_per_image_s>0.1"). Throws std::invalid_argument "--break 'ARG': ...".
struct BreakRule {
  enum class Op { kLess, kLessEqual, kGreater, kGreaterEqual };
  std::string score;
  Op op = Op::kLess;
  double level = 0;
  std::string text;  // as given
  bool Breaks(double value) const;
};
BreakRule ParseBreakRule(const std::string& arg);

struct BreakingPoint {
  bool found = false;
  double knob = 0;           // knob value of the breaking point (see the header comment)
  int first_broken = -1;     // index into the curve of the first point that breaks
  bool at_first_point = false;
  bool interpolated = false;
};
// x[i], y[i]: knob value and score of the curve's points in sweep order; points with a
// missing score (nullopt) are skipped. Throws std::invalid_argument on different sizes.
BreakingPoint FindBreakingPoint(const std::vector<double>& x, const std::vector<std::optional<double>>& y,
                                const BreakRule& rule);

// Percentile bootstrap of a ratio of sums over resampled units (scenes): each resample
// draws n units with replacement, the statistic is sum(num) / sum(den) (resamples with
// den 0 are skipped). `estimate` is the ratio over all units.
struct BootstrapOptions {
  int resamples = 1000;
  double confidence = 0.95;  // central interval
  std::uint64_t seed = 0x5EEDB007;
  bool IsValid(std::string* error) const;
};
struct Interval {
  double estimate = 0, lo = 0, hi = 0;
  int units = 0;  // units with den > 0
};
// units: (numerator, denominator) per unit, e.g. (recalled GTs, valid GTs) per scene.
// Empty or all-zero denominators: estimate = lo = hi = 0, units = 0. Throws
// std::invalid_argument on bad options or negative counts.
Interval BootstrapRatioCi(const std::vector<std::pair<double, double>>& units,
                          const BootstrapOptions& options = {});

// The scene statistic (a key of the point's "measured" object, tools/cmd_sweep.cc) that
// measures what a knob asks for, e.g. scene.visib_fract.min -> "visib_fract_mean",
// scene.num_distractors -> "distractors_mean", scene.camera.distance -> "camera_distance_mean";
// empty when no statistic measures the knob (detector and most sensor knobs).
std::string MeasuredStatOfKnob(const std::string& key);

}  // namespace testbed
