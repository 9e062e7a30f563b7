#pragma once
// TOD / CLUTSEG recognition (paper 003, sections 3.2.2 and 3.3): query features ->
// k-NN matching against the modelbase (multi-probe LSH for ORB, own or OpenCV FLANN's;
// FLANN KD-trees for SIFT; or brute force for comparison), optional ratio test, injective model-feature mapping -> per object
// RANSAC-PnP called repeatedly on the correspondences not yet used (each accepted pose a
// guess with a disjoint inlier set) -> ranking by inlier count -> refinement (matching
// against that object's model only) -> rejection below accept_threshold.
//
// Private to detectors/tod (includes OpenCV). A Recognizer is immutable after
// construction; Recognize() is const and thread-safe, and its result is a pure function
// of (modelbase, options, image, seed): the per-object detection RANSAC runs and the
// matching's fixed query chunks go to up to options.threads threads, each seeded by its
// own key, so the thread count never changes a result.
//
//   Recognizer rec(std::move(modelbase), options);
//   RecognitionResult r = rec.Recognize(gray, intrinsics, HashKey({seed, scene, im}));
//   if (!r.accepted.empty()) use(r.accepted[0]);
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "detectors/tod/modelbase.h"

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

struct PoseOptions {
  int ransac_iterations = 1000;
  double max_projection_error_px = 7;
  int min_inliers = 8;
  double min_distance_m = 0.05;  // a priori range of the object origin (thesis 4.4.2)
  double max_distance_m = 4.0;
  int max_guesses_per_object = 3;
  // Stop sampling once a consensus set this likely found the best pose (the adaptive
  // RANSAC bound, Fischler and Bolles / Hartley-Zisserman 4.7.1; ransac_iterations stays
  // the upper bound).
  double confidence = 0.99;
};

struct RecognitionOptions {
  MatchOptions detect_match;
  PoseOptions detect_pose;
  MatchOptions refine_match;  // ratio test off, as in the thesis
  PoseOptions refine_pose{1000, 5, 17};
  double accept_threshold = 10;
  bool all_guesses = false;  // false: the one refined guess per scene the thesis returns
  int threads = 0;  // per-object RANSAC and matching chunks in parallel (0: all cores);
                    // results do not depend on it
};

// A query-model feature pair. `model` indexes the object's ObjectModel arrays.
struct Correspondence {
  int query = 0;
  int object = 0;  // index into Modelbase::objects
  int model = 0;
  float distance = 0;  // Hamming (binary descriptors) or L2 (float descriptors)
};

struct Guess {
  int object = 0;  // index into Modelbase::objects
  int obj_id = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  std::vector<int> inliers;  // indices into the correspondence list it was estimated from
  int NumInliers() const { return static_cast<int>(inliers.size()); }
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

// RANSAC-PnP (P3P minimal samples solved by Grunert's method, a fourth point as pre-test,
// the adaptive iteration bound at options.confidence with ransac_iterations as its
// upper bound; seeded by `seed`) called repeatedly on the
// correspondences `subset` (indices into `corr`) not yet used; each pose with at least
// min_inliers inliers becomes a guess, its inliers leave the pool. Inlier sets are
// disjoint. Poses are refined by iterative PnP on their inliers. `initial` poses
// (refinement: the guesses being refined) are scored as hypotheses in every call: at
// 640x480 the single-object correspondence set has ~10 % inliers, too few for 1000
// four-point samples alone. `samples` (if set) accumulates the samples drawn.
std::vector<Guess> EstimateGuesses(const std::vector<Correspondence>& corr, const std::vector<int>& subset,
                                   const std::vector<cv::KeyPoint>& keypoints, const Modelbase& modelbase,
                                   const CameraIntrinsics& intrinsics, const PoseOptions& options,
                                   std::uint64_t seed, const std::vector<Eigen::Isometry3d>* initial = nullptr,
                                   long long* samples = nullptr);



struct RecognitionStats {
  int query_features = 0;
  int detect_correspondences = 0;
  int ransac_iterations = 0;  // P3P samples drawn, both stages
  int initial_guesses = 0;
  std::vector<int> initial_guess_inliers;  // ranked
  int refinements = 0;
  int refine_correspondences = 0;  // of the last refinement made
  int refine_inliers = 0;          // of the first accepted refined guess, 0 if none
  int accepted = 0;
  double time_features_s = 0, time_detect_match_s = 0, time_detect_pose_s = 0, time_refine_s = 0,
         time_total_s = 0;
  double cpu_total_s = 0;  // process CPU time of the call (all its threads)
};

struct RecognitionResult {
  std::vector<Correspondence> detect_correspondences;
  std::vector<Guess> initial_guesses;  // ranked by inliers, descending
  std::vector<Guess> accepted;         // refined, accepted; first = the scene's guess
  std::vector<std::vector<Correspondence>> refine_correspondences;  // per accepted guess
  Features query;
  RecognitionStats stats;
};

class Recognizer {
 public:
  // Builds the LSH (FLANN LSH, KD-tree or BF) indices: one over all objects, one per object.
  Recognizer(Modelbase modelbase, RecognitionOptions options, std::uint64_t index_seed = 1);
  ~Recognizer();
  const Modelbase& Models() const { return modelbase_; }
  const RecognitionOptions& Options() const { return options_; }
  // `pixel_scale` multiplies both stages' max projection errors (query resolution
  // relative to the resolution they were chosen for).
  RecognitionResult Recognize(const cv::Mat& image, const CameraIntrinsics& intrinsics,
                              const OrbOptions& orb, std::uint64_t seed, double pixel_scale = 1.0) const;

 private:
  Modelbase modelbase_;
  RecognitionOptions options_;
  std::unique_ptr<FeatureIndex> all_;
  std::vector<std::pair<int, int>> all_owners_;
  std::vector<std::unique_ptr<FeatureIndex>> per_object_;
  std::vector<std::vector<std::pair<int, int>>> per_object_owners_;
};

// Overlay for inspection: query keypoints (grey), each accepted guess's inliers (circles)
// with lines to their reprojected model points, object axes and "obj_id (inliers)".
cv::Mat DrawRecognition(const cv::Mat& color, const RecognitionResult& result, const Modelbase& modelbase,
                        const CameraIntrinsics& intrinsics);

}  // namespace testbed::tod
