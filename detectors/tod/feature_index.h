#pragma once
// TOD / CLUTSEG feature matching (paper 003, section 3.2.2): a k-NN index over model
// descriptors (multi-probe LSH for ORB, own or OpenCV FLANN's; FLANN KD-trees for SIFT;
// or brute force for comparison) and the matching step: k-NN, optional ratio test,
// injective model-feature mapping.
//
// Private to detectors/tod (includes OpenCV). A FeatureIndex is immutable after
// construction; Knn is const and thread-safe, and its result does not depend on the
// thread count (queries are searched in fixed chunks).
//
//   FeatureIndex index(descriptors, match_options, seed);
//   std::vector<Correspondence> c = MatchFeatures(index, owners, query_descriptors, match_options);
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace testbed::tod {

struct MatchOptions {
  // "lsh": multi-probe LSH over binary (ORB) descriptors: FLANN's LshIndex algorithm
  // (tables of lsh_key_bits random descriptor bits, probing the buckets up to
  // lsh_multi_probe bits away, exact Hamming ranking of the candidates) on flat tables;
  // "flann_lsh": the same algorithm and lsh_* parameters, but OpenCV's cvflann::LshIndex
  // itself (for comparison; binary descriptors only; its key bits differ from "lsh"'s, both
  // are seeded, so results differ but each is deterministic);
  // "kdtree": FLANN randomised KD-trees over float (SIFT) descriptors, L2;
  // "bf": brute force (Hamming for binary, L2 for float descriptors).
  std::string matcher = "lsh";
  int knn = 3;
  bool ratio_test = false;
  double ratio_threshold = 0.8;  // keep neighbour j if d_j < ratio * d_(last neighbour)
  int lsh_tables = 12, lsh_key_bits = 20, lsh_multi_probe = 2;  // FLANN defaults
  int kdtree_trees = 4, kdtree_checks = 32;                      // FLANN defaults
  int threads = 0;  // query rows are searched in fixed chunks on up to this many threads
                    // (0: all cores); results do not depend on it
};

// A query-model feature pair. `model` indexes the object's ObjectModel arrays.
struct Correspondence {
  int query = 0;
  int object = 0;  // index into Modelbase::objects
  int model = 0;
  float distance = 0;  // Hamming (binary descriptors) or L2 (float descriptors)
};

// k-NN index over a set of descriptors (rows of one CV_8U or CV_32F matrix). Throws
// std::invalid_argument when the matcher does not fit the descriptor type.
class FeatureIndex {
 public:
  FeatureIndex(cv::Mat descriptors, const MatchOptions& options, std::uint64_t seed);
  ~FeatureIndex();
  // Up to k neighbours per query row, ascending (distance, train row): (train row,
  // distance). Thread-safe; the result does not depend on options.threads.
  std::vector<std::vector<std::pair<int, float>>> Knn(const cv::Mat& query, int k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Matches, applies the ratio test (if on) and keeps, for each model feature, only the
// closest query feature (injective). `owners[r]` = (object, model row) of train row r.
std::vector<Correspondence> MatchFeatures(const FeatureIndex& index,
                                          const std::vector<std::pair<int, int>>& owners,
                                          const cv::Mat& query_descriptors, const MatchOptions& options);

}  // namespace testbed::tod
