#pragma once
// Descriptor matching for paper 002: nearest and second-nearest neighbours under L2,
// exact (brute force, the feature-matching benchmark 4.1) or approximate (FLANN
// randomized k-d trees, 4 trees, 512 checks: the recognition pipeline 4.2), with the
// nearest / second-nearest distance ratio; and 1-precision vs recall curves with their
// area (AUC) over matches ranked by that ratio.
//
//   std::vector<Match> m = RatioMatchExact(model_desc, scene_desc);
//   ApproxIndex index(scene_desc, 4, seed);  std::vector<Match> a = index.Match(model_desc, 512);
#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace testbed {
namespace local_shape {

struct Match {
  int query = -1;       // row of the query descriptors
  int target = -1;      // row of the target descriptors (the nearest neighbour)
  float distance = 0;   // L2 distance to the nearest
  float ratio = 1;      // nearest / second-nearest distance (1 with a single target)
};

// One match per valid query row (descriptors.h RowIsValid) among the valid target rows;
// none when the target has no valid row.
std::vector<Match> RatioMatchExact(const cv::Mat& query, const cv::Mat& target);

// FLANN randomized k-d trees over the valid target rows, built deterministically from
// `seed`. Thread-safe searches.
class ApproxIndex {
 public:
  ApproxIndex(const cv::Mat& target, int trees, std::uint64_t seed);
  ~ApproxIndex();
  std::vector<Match> Search(const cv::Mat& query, int checks) const;
  int Size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct PrcPoint {
  double one_minus_precision = 0, recall = 0;
};

struct Prc {
  std::vector<PrcPoint> curve;  // after each ranked match
  double auc = 0;               // area under recall over (1 - precision), trapezoids
  int matches = 0, correct = 0, possible = 0;
  // Precision of the best-ranked `fraction` of the matches (at least one).
  double PrecisionAtTop(double fraction) const;
  std::vector<char> ranked_correct;  // correctness in rank order
};

struct ScoredMatch {
  float ratio = 1;     // rank key, ascending (best first)
  bool correct = false;
  float distance = 0;  // L2 distance to the nearest (not the rank key)
};

// Ranks by ratio (ties keep input order); recall = correct / `possible` (the matches
// that could be correct: query seeds with a target seed).
Prc ComputePrc(std::vector<ScoredMatch> matches, int possible);

}  // namespace local_shape
}  // namespace testbed
