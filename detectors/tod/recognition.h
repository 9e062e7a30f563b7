#pragma once
// TOD / CLUTSEG recognition (paper 003, sections 3.2.2 and 3.3): query features ->
// k-NN matching against the modelbase (feature_index.h: multi-probe LSH for ORB, own or
// OpenCV FLANN's; FLANN KD-trees for SIFT; or brute force for comparison), optional ratio
// test, injective model-feature mapping -> per object (pnp.h)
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
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "detectors/tod/feature_index.h"
#include "detectors/tod/modelbase.h"
#include "detectors/tod/pnp.h"

namespace testbed::tod {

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
  using Clock = std::chrono::steady_clock;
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
  // Matching against all objects, per-object RANSAC, ranking (r.initial_guesses); returns
  // the time it ended (t1: when features were ready).
  Clock::time_point DetectStage(const CameraIntrinsics& K, const PoseOptions& detect_pose, std::uint64_t seed,
                                Clock::time_point t1, RecognitionResult* r) const;
  // Refinement of the ranked guesses against their object's model, rejection (r.accepted).
  void RefineStage(const CameraIntrinsics& K, const PoseOptions& refine_pose, std::uint64_t seed,
                   RecognitionResult* r) const;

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
