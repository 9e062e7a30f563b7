#pragma once
// Paper 002's recognition (4.2) for one object: ratio-ranked correspondences (model seed
// -> scene seed), the best `top_fraction` of them, RANSAC that samples 3 correspondences
// weighted by their quality (1 - distance ratio), a hypothesis' inliers = correspondences
// whose model point lands within `inlier_threshold_m` of its scene point, accepted with
// at least `min_inlier_fraction` of the model's seeds as inliers; then `icp_iterations`
// of PCL point-to-point ICP on the model seeds against the scene seeds near the pose.
//
//   SceneSeeds scene(points);                       // k-d tree over the scene seeds
//   PoseResult r = RecognizeObject(model_points, scene, matches, options, seed);
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "detectors/local_shape/matching.h"

namespace testbed {
namespace local_shape {

struct RecognitionOptions {
  double top_fraction = 0.10;        // paper: top 10 % of the correspondences
  int ransac_iterations = 5000;
  double inlier_threshold_m = 0.005;
  double min_inlier_fraction = 0.01;  // paper: 1 % inlier floor (of the model's seeds)
  int icp_iterations = 150;           // paper: 150 ICP iterations
  double icp_max_distance_m = 0.005;  // ICP correspondence distance
};

// The scene seeds with a k-d tree (PCL) for nearest-neighbour queries; seeds can be
// marked removed (paper's second experiment: a detected object's points leave the scene).
class SceneSeeds {
 public:
  explicit SceneSeeds(std::vector<Eigen::Vector3f> points);
  ~SceneSeeds();
  const std::vector<Eigen::Vector3f>& Points() const { return points_; }
  bool Removed(int i) const { return removed_[static_cast<size_t>(i)] != 0; }
  // Marks every seed within `radius_m` of any of `points` removed; returns how many.
  int RemoveNear(const std::vector<Eigen::Vector3f>& points, double radius_m);
  // Indices of non-removed seeds within `radius_m` of `centre`.
  std::vector<int> Within(const Eigen::Vector3f& centre, double radius_m) const;

 private:
  struct Impl;
  std::vector<Eigen::Vector3f> points_;
  std::vector<char> removed_;
  std::unique_ptr<Impl> impl_;
};

struct PoseResult {
  bool accepted = false;
  Eigen::Isometry3d scene_from_model = Eigen::Isometry3d::Identity();
  int correspondences = 0;      // used by RANSAC (after the top fraction)
  int inliers = 0;              // of the best hypothesis, over all correspondences
  int iterations = 0;
  double icp_fitness_m2 = 0;    // PCL's mean squared ICP distance
  double time_ransac_s = 0, time_icp_s = 0;
};

// `matches`: query = row of `model_points`, target = row of scene.Points(). Pure
// function of the inputs and `seed`.
PoseResult RecognizeObject(const std::vector<Eigen::Vector3f>& model_points, const SceneSeeds& scene,
                           const std::vector<Match>& matches, const RecognitionOptions& options,
                           std::uint64_t seed);

}  // namespace local_shape
}  // namespace testbed
