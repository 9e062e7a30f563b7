#pragma once
// Paper 000's representation: edgelets (short straight segments: centre and orientation,
// sampled from OpenCV's line segment detector along straight lines, at most
// max_length_px long) and constellations of n edgelets over a fixed path.
//
// A constellation c = (e_1..e_n) has vectors v_i = e_{i+1}.pos - e_i.pos. Its path is
// Theta = (theta_0..theta_{n-2}): theta_0 the base angle from e_1's orientation to v_1
// (in [0, pi): an edgelet's orientation has no sign, so v_1 may leave either way), and
// theta_i the signed turn from v_i to v_{i+1}. Its descriptor over a path is
// f = (Phi, Delta): phi_i = orientation of e_{i+1} relative to e_i (mod pi) and
// delta_i = ln(|v_{i+1}| / |v_i|) (the paper's ratio, taken as a logarithm so that the
// tolerance is relative). Both are invariant to 2D rotation, translation and scale.
//
// Angles are radians inside; the paper's epsilon and the descriptor tolerances are
// fractions of a full turn (epsilon 0.02 = 7.2 deg).
//
// The descriptor is built incrementally as edgelets are appended (DescriptorDims: step k
// appends edgelet k and adds phi_{k-1} and, from k = 2, delta_{k-2}), which is what lets
// the detector stop a search as soon as no library entry can match its prefix.
#include <array>
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace testbed::edgelets {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr int kMaxEdgelets = 8;            // n <= kMaxEdgelets
inline constexpr int kMaxDims = 2 * kMaxEdgelets - 3;

struct Edgelet {
  float x = 0, y = 0;  // centre, pixels
  float ori = 0;       // orientation, radians in [0, pi)
};

struct EdgeletOptions {
  double max_length_px = 10;   // paper: 10 px
  double min_segment_px = 5;   // LSD segments shorter than this are dropped
  double lsd_scale = 0.8;      // LSD's own image scale (OpenCV default 0.8)
  // Not in the paper: a segment is kept when the mean grey-level difference across it
  // (contrast_offset_px to either side of each edgelet centre) reaches this; 0 keeps all.
  double min_contrast = 0;
  double contrast_offset_px = 2;
  // Training views only (model.cc AddTrainingView), not in the paper: the silhouette's
  // edgelets come from LSD on the view's mask, the interior's from the colour image. The
  // training renderer's uniform grey background can have the grey level of the object (the
  // red screwdriver handle, the dark bracket), so that the silhouette, an edge on any real
  // background, has no contrast in the view and min_contrast drops it.
  bool mask_silhouette = false;
};

// Mean absolute grey-level difference across the segment (x0, y0) - (x1, y1), sampled at
// `samples` points along it, `offset_px` to either side along its normal.
double SegmentContrast(const cv::Mat& gray, double x0, double y0, double x1, double y1, int samples,
                       double offset_px);

// Edgelets of an 8-bit grey image: cv::createLineSegmentDetector (LSD_REFINE_STD), each
// segment cut into ceil(length / max_length_px) equal pieces; segments of less contrast than
// options.min_contrast are dropped. `mask` (CV_8U, optional):
// keep only edgelets whose centre lies on a non-zero pixel.
std::vector<Edgelet> ExtractEdgelets(const cv::Mat& gray, const EdgeletOptions& options,
                                     const cv::Mat& mask = cv::Mat());

// Angle helpers (radians).
double WrapTwoPi(double a);     // [0, 2 pi)
double WrapPi(double a);        // [0, pi)
double WrapSigned(double a);    // (-pi, pi]
double OrientationDiff(double a, double b);  // |a - b| mod pi, in [0, pi/2]

struct Path {
  int n = 5;                                  // edgelets per constellation
  std::array<double, kMaxEdgelets - 1> theta{};  // theta_0 in [0, pi); turns in (-pi, pi]
};

// A random path: theta_0 uniform in [0, pi), turns of magnitude in [min_turn, pi -
// min_turn] with random sign (near-straight paths are collinear: no affine fit).
Path RandomPath(int n, double min_turn_rad, std::uint64_t key);

// The direction (radians) of v_1 for start edgelet `e` and branch `side` (0 or 1).
inline double FirstDirection(const Edgelet& e, const Path& p, int side) {
  return e.ori + p.theta[0] + side * kPi;
}

// The descriptor values appended at step k (1 <= k < n): phi_{k-1}, and delta_{k-2} when
// k >= 2. Returns how many values were written to `out` (1 or 2).
int StepDims(const Edgelet* tuple, int k, double* out);
// Full descriptor (2n - 3 values: phi_0, [phi_1, delta_0], [phi_2, delta_1], ...).
int Descriptor(const std::vector<Edgelet>& edgelets, const int* idx, int n, double* out);
// Which of the dims are orientations (compared mod pi); the others are log ratios.
inline bool DimIsAngle(int d) { return d == 0 || (d % 2) == 1; }

// Per-image neighbour lists: for edgelet i, the other edgelets within [min_link_px,
// max_link_px], sorted by the direction from i to them. Built lazily per edgelet (the
// anytime search touches only some); not thread-safe (one per Detect call).
class NeighbourIndex {
 public:
  NeighbourIndex(const std::vector<Edgelet>& edgelets, double min_link_px, double max_link_px);
  // Edgelets j whose direction from i is within `tol` of `dir`, in order of closeness to
  // `dir`. Returns the number of neighbour entries examined (work units).
  int Cone(int i, double dir, double tol, std::vector<int>* out);
  int Size() const { return static_cast<int>(edgelets_.size()); }

 private:
  struct Entry {
    float dir;  // [0, 2 pi)
    int j;
  };
  const std::vector<Entry>& Row(int i);
  const std::vector<Edgelet>& edgelets_;
  double min_link_px_, max_link_px_;
  int cell_px_, grid_w_ = 0, grid_h_ = 0;
  std::vector<std::vector<int>> grid_;
  std::vector<std::vector<Entry>> rows_;
  std::vector<char> built_;
};

// Every constellation over `path` in one image (training): all tuples of distinct
// edgelets that follow the path within `eps` (radians), starting from every edgelet and
// both branches; at most `max_per_start` tuples per start edgelet and branch. Calls
// visit(idx) with n indices; returns the count.
template <typename Visit>
int ForEachConstellation(NeighbourIndex& index, const std::vector<Edgelet>& e, const Path& path, double eps,
                         int max_per_start, Visit&& visit);

}  // namespace testbed::edgelets

#include "detectors/edgelets/constellation_inl.h"
