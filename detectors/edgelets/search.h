#pragma once
// Paper 000's detection (III-B, III-D): for each fixed path in turn, pairs of test
// edgelets that satisfy the path's base angle, taken in random order; one constellation
// pursued per pair, its descriptor built incrementally against the path's library and the
// search cut as soon as no entry can match; for every matching library entry an affine
// homography from the 5 correspondences, iterative closest edgelet (ICE, eq. 1, distance
// eq. 2) and the cost E of eq. 3; a detection when E < alpha, its explained test edgelets
// removed from further search. Anytime: the search stops when the budget ends and returns
// what it has.
#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <vector>

#include "detectors/edgelets/constellation.h"
#include "detectors/edgelets/library.h"

namespace testbed::edgelets {

// One training view: its edgelets and what places a detection (box, pose).
struct ViewModel {
  int obj_id = 0;
  std::vector<Edgelet> edgelets;
  std::vector<Eigen::Vector2d> outline;  // convex hull of the view's mask, pixels
};

struct SearchOptions {
  double eps_rad = 0.02 * 2 * kPi;   // path tolerance (paper: epsilon 0.02 of a turn)
  double beta_px = 10;               // eq. 1 / 3: correspondence cut-off and miss penalty
  double lambda_px_per_rad = 10;     // eq. 2: orientation weight
  double alpha = 4.5;                // detection when E < alpha
  int ice_iterations = 5;
  int max_entries_per_match = 16;    // library entries verified per test constellation
  int max_candidate_tries = 8;       // cone candidates tried per step (one constellation per pair)
  bool backtrack = false;
  // Not the paper's: explained edgelets only stop new starting pairs, and at the end the
  // hits explaining most test edgelets are kept first (a hit is dropped when more than
  // max_claimed_fraction of its explained edgelets belong to kept ones). The paper (false):
  // explained edgelets leave every further search, so a false detection found first on an
  // object's edgelets deletes them before the true one is found.
  bool explain_best = false;
  double max_claimed_fraction = 0.3;
  bool explain_pairs = false;  // explain best: explained edgelets stop both edgelets of a pair            // complete a pair's constellation depth first (not the paper's greedy)
  double min_link_px = 4, max_link_px = 250;
  double min_scale = 0.4, max_scale = 2.5, max_anisotropy = 1.8;
  double min_matched_fraction = 0.5;  // of the view's edgelets (a detection explains enough)
  int min_matched = 10;               // and at least this many
};

// Wall-clock ("wall") or deterministic work-unit ("work") budget.
struct Budget {
  bool wall = true;
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  long long work_limit = -1;  // < 0: unlimited
  long long work = 0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  bool Expired() const {
    if (wall) return std::chrono::steady_clock::now() >= deadline;
    return work_limit >= 0 && work >= work_limit;
  }
};

struct Hit {
  int view = 0;
  int path = 0;
  Eigen::Matrix<double, 2, 3> affine;  // view pixels -> test pixels
  double cost = 0;                     // E
  int matched = 0;                     // view edgelets with a correspondence
  std::vector<int> explained;          // test edgelets {tau(e_i, H')}
  double found_s = 0;                  // seconds since Budget::start
};

struct SearchStats {
  long long pairs = 0, constellations = 0, library_matches = 0, verifications = 0;
  int paths_done = 0;
  bool stopped_at_budget = false;
};

// `alive`: test edgelets still searchable (restricted to search regions, and cleared as
// detections explain them). `seed` orders the pairs.
std::vector<Hit> Search(const std::vector<Edgelet>& test, std::vector<char>* alive,
                        const std::vector<PathLibrary>& libraries, const std::vector<ViewModel>& views,
                        const SearchOptions& options, std::uint64_t seed, Budget* budget, SearchStats* stats);

// Verification alone (ICE from `affine`, cost E, explained edgelets) of one view against the
// alive test edgelets: true and `*hit` filled when the map is plausible, whatever E is.
// For diagnosis (an oracle affine from the ground-truth pose) and tests.
bool VerifyHypothesis(const std::vector<Edgelet>& test, const std::vector<char>& alive,
                      const std::vector<ViewModel>& views, const SearchOptions& options, int view_index,
                      const Eigen::Matrix<double, 2, 3>& affine, Hit* hit);

// Least-squares affine q = A p + t over the pairs; false when degenerate.
bool FitAffine(const std::vector<Eigen::Vector2d>& p, const std::vector<Eigen::Vector2d>& q,
               Eigen::Matrix<double, 2, 3>* affine);
// An edgelet mapped by an affine map (position and orientation).
Edgelet MapEdgelet(const Eigen::Matrix<double, 2, 3>& affine, const Edgelet& e);
// Eq. 2.
double EdgeletDistance(const Edgelet& a, const Edgelet& b, double lambda_px_per_rad);

}  // namespace testbed::edgelets
