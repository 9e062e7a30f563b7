#include "detectors/local_shape/matching.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann/dist.h>
#include <opencv2/flann/kdtree_index.h>
#include <opencv2/flann/result_set.h>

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

// The k (<= 2) best (distance, index) pairs of one query, with the semantics of cvflann's
// KNNUniqueResultSet (what knnSearch uses: pairs ordered by distance, then index; a
// distance >= the worst of a full set is rejected; full once k pairs are in), without its
// std::set. The search below reads worstDist() for the early exit of the distance.
class BestK : public cvflann::ResultSet<float> {
 public:
  explicit BestK(int k) : k_(k) {}
  void Clear() {
    n_ = 0;
    full_ = false;
    worst_ = std::numeric_limits<float>::max();
  }
  bool full() const override { return full_; }
  float worstDist() const override { return worst_; }
  void addPoint(float dist, int index) override {
    if (dist >= worst_) return;
    const unsigned ui = static_cast<unsigned>(index);
    for (int j = 0; j < n_; ++j)
      if (d_[j] == dist && i_[j] == ui) return;  // already in (a set)
    int pos = n_;
    while (pos > 0 && (dist < d_[pos - 1] || (dist == d_[pos - 1] && ui < i_[pos - 1]))) --pos;
    const int last = std::min(n_, k_ - 1);  // a full set drops its largest
    for (int j = last; j > pos; --j) d_[j] = d_[j - 1], i_[j] = i_[j - 1];
    if (pos < k_) d_[pos] = dist, i_[pos] = ui;
    n_ = std::min(n_ + 1, k_);
    if (n_ == k_) full_ = true, worst_ = d_[k_ - 1];
  }
  int Size() const { return n_; }
  float Dist(int j) const { return d_[j]; }
  int Index(int j) const { return static_cast<int>(i_[j]); }

 private:
  int k_, n_ = 0;
  bool full_ = false;
  float worst_ = std::numeric_limits<float>::max();
  float d_[2] = {0, 0};
  unsigned i_[2] = {0, 0};
};

// The result set the running search fills, per thread (read by EarlyExitL2).
thread_local const BestK* tls_result = nullptr;

// Sparse rows (3DSC, USC: most of their 1960-1980 bins are 0): per row and per query a bit
// per group of 4 floats, set when the group holds a non-zero value. A group that is 0 in
// both vectors adds exactly +0 to the running sum (and cannot trigger the early exit), so
// skipping it leaves every distance bit-identical.
struct SparseGroups {
  const float* base = nullptr;  // the index's data, row-major
  size_t cols = 0, rows = 0, words = 0;
  const std::uint64_t* row_masks = nullptr;  // rows x words
  const std::uint64_t* query_mask = nullptr;  // words
};
thread_local const SparseGroups* tls_sparse = nullptr;

void GroupMask(const float* v, size_t cols, size_t words, std::uint64_t* mask) {
  std::fill(mask, mask + words, 0);
  for (size_t g = 0; g < cols / 4; ++g)
    if (v[4 * g] != 0 || v[4 * g + 1] != 0 || v[4 * g + 2] != 0 || v[4 * g + 3] != 0) mask[g / 64] |= 1ull << (g % 64);
}

// cvflann::L2<float> with the same arithmetic (groups of 4 summed in the same order), which
// stops once the partial sum exceeds the current result set's worst distance. The kd-tree
// passes no worst distance to its leaf distances; a partial sum above it is rejected by
// addPoint exactly as the full one (sums of squares only grow), so the neighbours and
// their distances are the stock search's, bit for bit.
struct EarlyExitL2 {
  typedef cvflann::True is_kdtree_distance;
  typedef cvflann::True is_vector_space_distance;
  typedef float ElementType;
  typedef float ResultType;
  typedef float CentersType;
  template <typename Iterator1, typename Iterator2>
  ResultType operator()(Iterator1 a, Iterator2 b, size_t size, ResultType worst_dist = -1) const {
    if (worst_dist <= 0 && tls_result) worst_dist = tls_result->worstDist();
    if (const SparseGroups* sp = tls_sparse) {
      const float* row = &*a;
      if (sp->query_mask && row >= sp->base && row < sp->base + sp->rows * sp->cols && size == sp->cols &&
          static_cast<size_t>(row - sp->base) % sp->cols == 0)
        return Sparse(row, &*b, size, worst_dist, sp->row_masks + static_cast<size_t>(row - sp->base) / sp->cols * sp->words,
                      sp->query_mask, sp->words);
    }
    ResultType result = ResultType();
    ResultType diff0, diff1, diff2, diff3;
    Iterator1 last = a + size;
    Iterator1 lastgroup = last - 3;
    while (a < lastgroup) {
      diff0 = (ResultType)(a[0] - b[0]);
      diff1 = (ResultType)(a[1] - b[1]);
      diff2 = (ResultType)(a[2] - b[2]);
      diff3 = (ResultType)(a[3] - b[3]);
      result += diff0 * diff0 + diff1 * diff1 + diff2 * diff2 + diff3 * diff3;
      a += 4;
      b += 4;
      if ((worst_dist > 0) && (result > worst_dist)) return result;
    }
    while (a < last) {
      diff0 = (ResultType)(*a++ - *b++);
      result += diff0 * diff0;
    }
    return result;
  }
  template <typename U, typename V>
  inline ResultType accum_dist(const U& a, const V& b, int) const {
    return (a - b) * (a - b);
  }
  // The loop above over the groups non-zero in either vector (ascending), then the tail.
  static ResultType Sparse(const float* a, const float* b, size_t size, ResultType worst_dist, const std::uint64_t* ra,
                           const std::uint64_t* rb, size_t words) {
    ResultType result = ResultType();
    ResultType diff0, diff1, diff2, diff3;
    for (size_t w = 0; w < words; ++w) {
      std::uint64_t m = ra[w] | rb[w];
      while (m) {
        const size_t g = w * 64 + static_cast<size_t>(__builtin_ctzll(m));
        m &= m - 1;
        const float* x = a + 4 * g;
        const float* y = b + 4 * g;
        diff0 = (ResultType)(x[0] - y[0]);
        diff1 = (ResultType)(x[1] - y[1]);
        diff2 = (ResultType)(x[2] - y[2]);
        diff3 = (ResultType)(x[3] - y[3]);
        result += diff0 * diff0 + diff1 * diff1 + diff2 * diff2 + diff3 * diff3;
        if ((worst_dist > 0) && (result > worst_dist)) return result;
      }
    }
    for (size_t k = size / 4 * 4; k < size; ++k) {
      diff0 = (ResultType)(a[k] - b[k]);
      result += diff0 * diff0;
    }
    return result;
  }
};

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
  SparseGroups sparse;            // used when most groups of the data are 0
  std::vector<std::uint64_t> row_masks;
  std::unique_ptr<cvflann::Matrix<float>> matrix;
  std::unique_ptr<cvflann::KDTreeIndex<EarlyExitL2>> index;
};

ApproxIndex::ApproxIndex(const cv::Mat& target, int trees, std::uint64_t seed) : impl_(new Impl) {
  impl_->data = ValidRows(target, &impl_->rows);
  if (impl_->data.rows == 0) return;
  impl_->matrix = std::make_unique<cvflann::Matrix<float>>(impl_->data.ptr<float>(), static_cast<size_t>(impl_->data.rows),
                                                           static_cast<size_t>(impl_->data.cols));
  impl_->index = std::make_unique<cvflann::KDTreeIndex<EarlyExitL2>>(*impl_->matrix, cvflann::KDTreeIndexParams(trees));
  // The trees' random splits draw from cv::theRNG() (thread-local): seeded for the build,
  // so the index is a pure function of (descriptors, seed).
  const cv::RNG saved = cv::theRNG();
  cv::theRNG() = cv::RNG(seed | 1);
  impl_->index->buildIndex();
  cv::theRNG() = saved;
  // Group masks when at least half of the data's groups of 4 are 0 (3DSC, USC; results do
  // not depend on it, only the time).
  const size_t cols = static_cast<size_t>(impl_->data.cols), nrows = static_cast<size_t>(impl_->data.rows);
  const size_t words = (cols / 4 + 63) / 64;
  if (words > 0) {
    impl_->row_masks.assign(nrows * words, 0);
    size_t set = 0;
    for (size_t r = 0; r < nrows; ++r) {
      GroupMask(impl_->data.ptr<float>(static_cast<int>(r)), cols, words, &impl_->row_masks[r * words]);
      for (size_t w = 0; w < words; ++w) set += static_cast<size_t>(__builtin_popcountll(impl_->row_masks[r * words + w]));
    }
    if (2 * set <= nrows * (cols / 4)) {
      impl_->sparse.base = impl_->data.ptr<float>();
      impl_->sparse.cols = cols;
      impl_->sparse.rows = nrows;
      impl_->sparse.words = words;
      impl_->sparse.row_masks = impl_->row_masks.data();
    } else {
      impl_->row_masks.clear();
    }
  }
}

ApproxIndex::~ApproxIndex() = default;

int ApproxIndex::Size() const { return impl_->data.rows; }

std::vector<Match> ApproxIndex::Search(const cv::Mat& query, int checks) const {
  std::vector<Match> out;
  if (!impl_->index) return out;
  std::vector<int> qrows;
  cv::Mat q = ValidRows(query, &qrows);
  if (q.rows == 0) return out;
  // cvflann's knnSearch (NNIndex::knnSearch: per query a cleared unique result set,
  // findNeighbors, the pairs in ascending order) with BestK and the early-exit distance.
  const int k = std::min(2, impl_->data.rows);
  const cvflann::SearchParams params(checks);
  BestK best(k);
  tls_result = &best;
  SparseGroups sparse = impl_->sparse;
  std::vector<std::uint64_t> qmask(sparse.words);
  tls_sparse = sparse.row_masks ? &sparse : nullptr;
  out.reserve(static_cast<size_t>(q.rows));
  for (int i = 0; i < q.rows; ++i) {
    best.Clear();
    if (tls_sparse) {
      GroupMask(q.ptr<float>(i), sparse.cols, sparse.words, qmask.data());
      sparse.query_mask = qmask.data();
    }
    impl_->index->findNeighbors(best, q.ptr<float>(i), params);
    if (best.Size() < 1) continue;
    const int a = best.Index(0);
    if (a < 0 || a >= impl_->data.rows) continue;
    Match m;
    m.query = qrows[static_cast<size_t>(i)];
    m.target = impl_->rows[static_cast<size_t>(a)];
    m.distance = std::sqrt(best.Dist(0));  // L2 functor: squared distances
    m.ratio = k > 1 && best.Size() > 1 ? Ratio(m.distance, std::sqrt(best.Dist(1))) : 1.f;
    out.push_back(m);
  }
  tls_result = nullptr;
  tls_sparse = nullptr;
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
