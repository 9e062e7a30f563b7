#include "detectors/local_shape/matching.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann/dist.h>
#include <opencv2/flann/kdtree_index.h>

#include "detectors/local_shape/descriptors.h"

namespace testbed {
namespace local_shape {
namespace {

// The valid rows of `d` (compact copy) and their original indices.
cv::Mat ValidRows(const cv::Mat& d, std::vector<int>* rows) {
  rows->clear();
  for (int r = 0; r < d.rows; ++r)
    if (RowIsValid(d, r)) rows->push_back(r);
  cv::Mat out(static_cast<int>(rows->size()), d.cols, CV_32F);
  for (size_t i = 0; i < rows->size(); ++i) d.row((*rows)[i]).copyTo(out.row(static_cast<int>(i)));
  return out;
}

float Ratio(float d1, float d2) { return d2 > 0 ? d1 / d2 : (d1 > 0 ? 1.f : 0.f); }

}  // namespace

std::vector<Match> RatioMatchExact(const cv::Mat& query, const cv::Mat& target) {
  std::vector<int> qrows, trows;
  const cv::Mat q = ValidRows(query, &qrows), t = ValidRows(target, &trows);
  std::vector<Match> out;
  if (q.rows == 0 || t.rows == 0) return out;
  cv::BFMatcher bf(cv::NORM_L2, false);
  std::vector<std::vector<cv::DMatch>> knn;
  bf.knnMatch(q, t, knn, std::min(2, t.rows));
  for (const auto& k : knn) {
    if (k.empty()) continue;
    Match m;
    m.query = qrows[static_cast<size_t>(k[0].queryIdx)];
    m.target = trows[static_cast<size_t>(k[0].trainIdx)];
    m.distance = k[0].distance;
    m.ratio = k.size() > 1 ? Ratio(k[0].distance, k[1].distance) : 1.f;
    out.push_back(m);
  }
  return out;
}

struct ApproxIndex::Impl {
  cv::Mat data;
  std::vector<int> rows;
  std::unique_ptr<cvflann::Matrix<float>> matrix;
  std::unique_ptr<cvflann::KDTreeIndex<cvflann::L2<float>>> index;
};

ApproxIndex::ApproxIndex(const cv::Mat& target, int trees, std::uint64_t seed) : impl_(new Impl) {
  impl_->data = ValidRows(target, &impl_->rows);
  if (impl_->data.rows == 0) return;
  impl_->matrix = std::make_unique<cvflann::Matrix<float>>(impl_->data.ptr<float>(), static_cast<size_t>(impl_->data.rows),
                                                           static_cast<size_t>(impl_->data.cols));
  impl_->index = std::make_unique<cvflann::KDTreeIndex<cvflann::L2<float>>>(*impl_->matrix,
                                                                           cvflann::KDTreeIndexParams(trees));
  // The trees' random splits draw from cv::theRNG() (thread-local): seeded for the build,
  // so the index is a pure function of (descriptors, seed).
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(seed | 1);
  impl_->index->buildIndex();
  cv::theRNG() = saved;
}

ApproxIndex::~ApproxIndex() = default;

int ApproxIndex::Size() const { return impl_->data.rows; }

std::vector<Match> ApproxIndex::Search(const cv::Mat& query, int checks) const {
  std::vector<Match> out;
  if (!impl_->index) return out;
  std::vector<int> qrows;
  cv::Mat q = ValidRows(query, &qrows);
  if (q.rows == 0) return out;
  const int k = std::min(2, impl_->data.rows);
  std::vector<int> idx(static_cast<size_t>(q.rows) * k, -1);
  std::vector<float> dist(static_cast<size_t>(q.rows) * k, 0);
  cvflann::Matrix<float> qm(q.ptr<float>(), static_cast<size_t>(q.rows), static_cast<size_t>(q.cols));
  cvflann::Matrix<int> im(idx.data(), static_cast<size_t>(q.rows), static_cast<size_t>(k));
  cvflann::Matrix<float> dm(dist.data(), static_cast<size_t>(q.rows), static_cast<size_t>(k));
  impl_->index->knnSearch(qm, im, dm, k, cvflann::SearchParams(checks));
  for (int i = 0; i < q.rows; ++i) {
    const int a = idx[static_cast<size_t>(i) * k];
    if (a < 0 || a >= impl_->data.rows) continue;
    Match m;
    m.query = qrows[static_cast<size_t>(i)];
    m.target = impl_->rows[static_cast<size_t>(a)];
    m.distance = std::sqrt(dist[static_cast<size_t>(i) * k]);  // L2 functor: squared distances
    m.ratio = k > 1 ? Ratio(m.distance, std::sqrt(dist[static_cast<size_t>(i) * k + 1])) : 1.f;
    out.push_back(m);
  }
  return out;
}

double Prc::PrecisionAtTop(double fraction) const {
  if (ranked_correct.empty()) return 0;
  const size_t n = std::max<size_t>(1, static_cast<size_t>(std::floor(fraction * static_cast<double>(ranked_correct.size()))));
  size_t c = 0;
  for (size_t i = 0; i < n; ++i) c += ranked_correct[i] ? 1 : 0;
  return static_cast<double>(c) / static_cast<double>(n);
}

Prc ComputePrc(std::vector<ScoredMatch> matches, int possible) {
  std::stable_sort(matches.begin(), matches.end(),
                   [](const ScoredMatch& a, const ScoredMatch& b) { return a.ratio < b.ratio; });
  Prc prc;
  prc.matches = static_cast<int>(matches.size());
  prc.possible = possible;
  PrcPoint last;  // (0, 0)
  for (size_t i = 0; i < matches.size(); ++i) {
    prc.correct += matches[i].correct ? 1 : 0;
    prc.ranked_correct.push_back(matches[i].correct ? 1 : 0);
    PrcPoint p;
    p.one_minus_precision = 1.0 - static_cast<double>(prc.correct) / static_cast<double>(i + 1);
    p.recall = possible > 0 ? static_cast<double>(prc.correct) / possible : 0;
    // Trapezoids in rank order; a step back in (1 - precision) subtracts, so the area is
    // that under the curve's envelope as it is traversed.
    prc.auc += (p.one_minus_precision - last.one_minus_precision) * 0.5 * (p.recall + last.recall);
    prc.curve.push_back(p);
    last = p;
  }
  prc.auc = std::max(0.0, prc.auc);
  return prc;
}

}  // namespace local_shape
}  // namespace testbed
