#pragma once
// TOD / CLUTSEG pose estimation (paper 003, section 3.2.2): RANSAC-PnP over 3D-2D
// correspondences (P3P by Grunert's method plus a fourth point as pre-test, the adaptive
// iteration bound), iterative PnP refinement on the consensus set, repeated on the
// correspondences not yet used so that each accepted pose is a guess with a disjoint
// inlier set.
//
// Private to detectors/tod (includes OpenCV). EstimateGuesses is a pure function of its
// arguments (seeded by `seed`), safe to call from several threads at once.
//
//   std::vector<Guess> g = EstimateGuesses(corr, subset, keypoints, modelbase, K, pose, seed);
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "detectors/tod/feature_index.h"
#include "detectors/tod/modelbase.h"

namespace testbed::tod {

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

struct Guess {
  int object = 0;  // index into Modelbase::objects
  int obj_id = 0;
  Eigen::Isometry3d cam_from_obj = Eigen::Isometry3d::Identity();
  std::vector<int> inliers;  // indices into the correspondence list it was estimated from
  int NumInliers() const { return static_cast<int>(inliers.size()); }
};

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

}  // namespace testbed::tod
