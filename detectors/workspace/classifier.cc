#include "detectors/workspace/classifier.h"

#include <algorithm>
#include <cstdlib>
#include <map>
#include <mutex>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/ml.hpp>
#include <pcl/features/esf.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

namespace testbed::sharework {

MultiViewStrategy ParseMultiViewStrategy(const std::string& name) {
  if (name == "fusion") return MultiViewStrategy::kFusion;
  if (name == "concat") return MultiViewStrategy::kConcat;
  if (name == "concat_voxel") return MultiViewStrategy::kConcatVoxel;
  throw std::invalid_argument("multiview: must be fusion, concat or concat_voxel (got " + name + ")");
}

namespace {
std::mutex& RandMutex() {
  static std::mutex m;
  return m;
}
pcl::PointCloud<pcl::PointXYZ>::Ptr ToPcl(const std::vector<Eigen::Vector3f>& points) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(points.size());
  for (const auto& p : points) cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  return cloud;
}
}  // namespace

std::vector<float> EsfDescriptor(const std::vector<Eigen::Vector3f>& points, std::uint64_t seed) {
  if (points.size() < 3) return {};
  pcl::ESFEstimation<pcl::PointXYZ, pcl::ESFSignature640> esf;
  esf.setInputCloud(ToPcl(points));
  pcl::PointCloud<pcl::ESFSignature640> out;
  {
    std::lock_guard<std::mutex> lock(RandMutex());
    std::srand(static_cast<unsigned>(seed ^ (seed >> 32)));
    esf.compute(out);
  }
  if (out.empty()) return {};
  return std::vector<float>(out[0].histogram, out[0].histogram + 640);
}

std::vector<Eigen::Vector3f> VoxelFilter(const std::vector<Eigen::Vector3f>& points, double leaf_m) {
  if (points.empty()) return {};
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(ToPcl(points));
  const float l = static_cast<float>(leaf_m);
  vg.setLeafSize(l, l, l);
  pcl::PointCloud<pcl::PointXYZ> out;
  vg.filter(out);
  std::vector<Eigen::Vector3f> r;
  r.reserve(out.size());
  for (const auto& p : out) r.emplace_back(p.x, p.y, p.z);
  return r;
}

struct SegmentClassifier::Impl {
  cv::Ptr<cv::ml::RTrees> forest;
  std::vector<int> classes;  // sorted obj_ids
  mutable std::mutex mutex;
};

SegmentClassifier::SegmentClassifier(ClassifierOptions o) : options_(o), impl_(std::make_unique<Impl>()) {}
SegmentClassifier::~SegmentClassifier() = default;

bool SegmentClassifier::Trained() const { return impl_->forest && impl_->forest->isTrained(); }

void SegmentClassifier::Train(const std::vector<std::vector<float>>& descriptors, const std::vector<int>& obj_ids) {
  if (descriptors.empty() || descriptors.size() != obj_ids.size())
    throw std::invalid_argument("sharework classifier: no training segments");
  const int dim = static_cast<int>(descriptors[0].size());
  cv::Mat samples(static_cast<int>(descriptors.size()), dim, CV_32F), responses(samples.rows, 1, CV_32S);
  for (int i = 0; i < samples.rows; ++i) {
    std::copy(descriptors[i].begin(), descriptors[i].end(), samples.ptr<float>(i));
    responses.at<int>(i) = obj_ids[i];
  }
  impl_->classes = obj_ids;
  std::sort(impl_->classes.begin(), impl_->classes.end());
  impl_->classes.erase(std::unique(impl_->classes.begin(), impl_->classes.end()), impl_->classes.end());
  cv::theRNG().state = 0x5A5A5A5Aull;  // RTrees draws its bootstrap samples from theRNG
  impl_->forest = cv::ml::RTrees::create();
  impl_->forest->setMaxDepth(options_.max_depth);
  impl_->forest->setMinSampleCount(options_.min_sample_count);
  impl_->forest->setActiveVarCount(0);  // sqrt(dim)
  impl_->forest->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, options_.trees, 0));
  impl_->forest->train(cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, responses));
}

ClassVote SegmentClassifier::PredictFused(const std::vector<std::vector<float>>& descriptors) const {
  ClassVote out;
  if (!Trained()) return out;
  std::map<int, double> sum;
  int used = 0;
  for (const auto& d : descriptors) {
    if (d.empty()) continue;
    cv::Mat sample(1, static_cast<int>(d.size()), CV_32F, const_cast<float*>(d.data())), votes;
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->forest->getVotes(sample, votes, 0);
    }
    // Row 0: the class labels, row 1: the votes of the sample.
    double total = 0;
    for (int c = 0; c < votes.cols; ++c) total += votes.at<int>(1, c);
    for (int c = 0; c < votes.cols; ++c) sum[votes.at<int>(0, c)] += votes.at<int>(1, c) / std::max(1.0, total);
    ++used;
  }
  if (used == 0) return out;
  for (const auto& [id, s] : sum) {
    out.fractions.push_back({id, s / used});
    if (s / used > out.fraction) out.obj_id = id, out.fraction = s / used;
  }
  return out;
}

ClassVote SegmentClassifier::Predict(const std::vector<float>& descriptor) const {
  return PredictFused({descriptor});
}

void SegmentClassifier::Save(const std::filesystem::path& file) const {
  if (Trained()) impl_->forest->save(file.string());
}

void SegmentClassifier::Load(const std::filesystem::path& file) {
  impl_->forest = cv::ml::RTrees::load(file.string());
}

}  // namespace testbed::sharework
