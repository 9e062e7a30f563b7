#pragma once
// Paper 004, section 5: classifying a segment by a global shape descriptor of its points
// with a classical learner. The descriptor is PCL's Ensemble of Shape Functions (ESF, 640
// bins, pose-invariant, made for partial clouds), the learner an OpenCV ml random forest
// (RTrees). The three multi-view strategies of Fig. 11 differ only in what is described:
// each camera's part separately with the class votes fused ("fusion"), all parts
// concatenated ("concat"), or concatenated and voxel-filtered ("concat_voxel", the
// paper's choice).
//
//   SegmentClassifier c(options);
//   c.Train(descriptors, labels);               // from the pipeline's own segments
//   ClassVote v = c.Predict(EsfDescriptor(points, seed));
//
// PCL and OpenCV ml stay in classifier.cc. Predict is const and thread-safe.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace testbed::sharework {

enum class MultiViewStrategy { kFusion, kConcat, kConcatVoxel };
// "fusion" | "concat" | "concat_voxel"; throws std::invalid_argument otherwise.
MultiViewStrategy ParseMultiViewStrategy(const std::string& name);

// ESF of the points (metres). ESF samples point pairs with std::rand: the generator is
// seeded with `seed` under a process-wide lock, so the descriptor is a pure function of
// (points, seed). Empty for fewer than 3 points.
std::vector<float> EsfDescriptor(const std::vector<Eigen::Vector3f>& points, std::uint64_t seed);

// Points reduced to one per occupied leaf (pcl::VoxelGrid centroids).
std::vector<Eigen::Vector3f> VoxelFilter(const std::vector<Eigen::Vector3f>& points, double leaf_m);

struct ClassifierOptions {
  int trees = 100;
  int max_depth = 25;
  int min_sample_count = 2;
};

struct ClassVote {
  int obj_id = 0;         // 0: untrained
  double fraction = 0;    // votes for obj_id / trees
  std::vector<std::pair<int, double>> fractions;  // per class (obj_id, vote fraction)
};

class SegmentClassifier {
 public:
  explicit SegmentClassifier(ClassifierOptions options = {});
  ~SegmentClassifier();
  void Train(const std::vector<std::vector<float>>& descriptors, const std::vector<int>& obj_ids);
  bool Trained() const;
  ClassVote Predict(const std::vector<float>& descriptor) const;
  // Class votes averaged over several descriptors of one item (the "fusion" strategy).
  ClassVote PredictFused(const std::vector<std::vector<float>>& descriptors) const;
  void Save(const std::filesystem::path& file) const;
  void Load(const std::filesystem::path& file);

 private:
  struct Impl;
  ClassifierOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace testbed::sharework
